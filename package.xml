<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pneumatic_suspension</name>
  <version>0.1.0</version>
  <description>
    Real-time simulation of railway pneumatic secondary suspensions (airspring
    bellows, pipes, auxiliary tanks) after Docquier, Fisette and Jeanmart:
    a pure-Python physics core and ROS 2 nodes over it.
  </description>
  <maintainer email="maintainers@users.noreply.github.com">pneumatic_suspension maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- The interfaces of msg_defs/msg and the Python package, one ament_cmake package
       (CMakeLists.txt says why not ament_python). -->
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- The recorder and bag replay: rosdep's pip key mcap-ros2-support (ros/rosdistro,
       rosdep/python.yaml), which brings mcap, its dependency; rosdep has no key of mcap
       alone. setup.py declares both. -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
