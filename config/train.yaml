# A train of eight cars of config/car.yaml in one circuit: 32 airsprings, one model node.
#
#   pneumatic_model_node --ros-args -p config_file:=config/train.yaml -r __ns:=/train
#   pneumatic-suspension simulate --config config/train.yaml --frequency 1 --cycles 2
#
# Airsprings are named <car>.<airspring> (car3.1L), chambers and connectors
# <car>.<name> (car3.bellow_1L). The main reservoirs of consecutive cars are
# joined by the main reservoir pipe that runs along the train.
train:
  cars:
    car1: car.yaml
    car2: car.yaml
    car3: car.yaml
    car4: car.yaml
    car5: car.yaml
    car6: car.yaml
    car7: car.yaml
    car8: car.yaml
  main_pipe:
    chamber: main_reservoir
    kind: fanno_differential
    # A car's length of pipe between coupled cars (assumptions: 26 m cars, a main
    # reservoir pipe of 25 mm bore).
    length_m: 26.0
    diameter_m: 0.025
