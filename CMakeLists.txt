# colcon builds pneumatic_suspension as one ament_cmake package: the ROS 2
# interfaces of msg_defs/msg (rosidl generates pneumatic_suspension.msg) and
# the Python package beside them, in one install tree. (ament_python cannot
# generate interfaces, and in Jazzy one package cannot both generate them and
# ament_python_install_package its own name: ros2/rosidl_python#141.)
# setup.py serves pip installs of the same Python package.
cmake_minimum_required(VERSION 3.8)
project(pneumatic_suspension)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg_defs/msg/CircuitState.msg" "msg_defs/msg/VehicleState.msg"
  DEPENDENCIES std_msgs)

# The hand-written modules, beside the generated pneumatic_suspension/msg.
install(DIRECTORY ${PROJECT_NAME}/ DESTINATION ${PYTHON_INSTALL_DIR}/${PROJECT_NAME}
  PATTERN "__pycache__" EXCLUDE
  PATTERN "msg" EXCLUDE
  PATTERN "*.so" EXCLUDE)

# The executables `ros2 run` finds in lib/<package>/, as the console scripts
# of setup.py (same names, same entry points).
set(ENTRY_POINTS
  "pneumatic-suspension=pneumatic_suspension.cli:main"
  "pneumatic_model_node=pneumatic_suspension.nodes.entry_points:pneumatic_model_node"
  "excitation_node=pneumatic_suspension.nodes.entry_points:excitation_node"
  "recorder_node=pneumatic_suspension.nodes.entry_points:recorder_node"
  "vehicle_node=pneumatic_suspension.nodes.entry_points:vehicle_node")
foreach(entry ${ENTRY_POINTS})
  string(REGEX MATCH "^([^=]+)=([^:]+):(.+)$" _ ${entry})
  set(script ${CMAKE_CURRENT_BINARY_DIR}/scripts/${CMAKE_MATCH_1})
  file(WRITE ${script}
    "#!/usr/bin/env python3\nimport sys\nfrom ${CMAKE_MATCH_2} import ${CMAKE_MATCH_3}\n"
    "sys.exit(${CMAKE_MATCH_3}())\n")
  install(PROGRAMS ${script} DESTINATION lib/${PROJECT_NAME})
endforeach()

install(DIRECTORY config/ DESTINATION share/${PROJECT_NAME}/config FILES_MATCHING PATTERN "*.yaml")
install(FILES msg_defs/interfaces.yaml DESTINATION share/${PROJECT_NAME}/msg_defs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
