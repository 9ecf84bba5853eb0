# ROS 2 parameter file of pneumatic_model_node: Table 1 of the paper, the same
# keys and values as paper_table1.yaml (test/test_model_node.py keeps them equal).
#   ros2 run pneumatic_suspension pneumatic_model_node --ros-args --params-file <this file>
# Every key, its unit and its range: `pneumatic-suspension keys`.
/**:
  ros__parameters:
    rate_hz: 1000.0               # fixed integration rate [Hz]
    lockstep: false               # true: advance to each input's stamp (co-simulation)
    airspring_name: ""            # JointState entry of this airspring; empty: the first
    frame_id: airspring
    hold_horizon_s: 0.02          # extrapolation of the latest input, then held [s]
    max_sample_gap_s: 1.0         # stamps further ahead of the model are refused [s]

    model: fanno_differential
    initial_pressure_Pa: 400000.0   # absolute
    initial_temperature_K: 293.0
    atmospheric_pressure_Pa: 101325.0
    bellow:
      volume_m3: 0.0116
      volume_gradient_m2: 0.13
      effective_area_m2: 0.13
      # Adiabatic, as the paper's test: the air heats up over 2 K per cycle at
      # 10 Hz. For runs longer than a few seconds delete these two lines (the
      # defaults, 100 here and 50 in tank, docs/models.md) or set your own.
      heat_transfer_coefficient_W_m2K: 0.0
    tank:
      volume_m3: 0.027
      heat_transfer_coefficient_W_m2K: 0.0
    pipe:
      length_m: 1.0
      diameter_m: 0.018
      roughness_m: 0.00015
      friction: fully_rough
      lumped_loss: 1.0
      fanno_delay_per_kg: 1250.0
