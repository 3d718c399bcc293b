<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_bringup</name>
  <version>0.1.0</version>
  <description>Launcher tf-fly: starts the reference, simulation and controller nodes as processes, waits for the end of the flight and prints the tracking summary.</description>
  <maintainer email="tf-maintainers@example.com">Terrain-following project maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>tf_core</exec_depend>
  <exec_depend>tf_ros</exec_depend>
  <exec_depend>tf_sim_node</exec_depend>
  <exec_depend>tf_controller_node</exec_depend>
  <exec_depend>tf_reference_node</exec_depend>
  <exec_depend>tf_bag</exec_depend>
  <exec_depend>tf_live_view</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip only (no rosdep key), required in setup.py: pyarrow (tf-fly, a campaign flight) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
