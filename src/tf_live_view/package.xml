<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_live_view</name>
  <version>0.1.0</version>
  <description>Live view of a running flight in Foxglove: serves the flight's topics (state, command, controller diagnostics, flight status, terrain and reference paths) over the Foxglove WebSocket protocol on 127.0.0.1, as CDR with their ros2msg schemas, and ships a Foxglove layout for them.</description>
  <maintainer email="tf-maintainers@example.com">Terrain-following project maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>tf_core</exec_depend>
  <exec_depend>tf_ros</exec_depend>
  <exec_depend>tf_bag</exec_depend>
  <!-- pip only (no rosdep key): foxglove-sdk, the Foxglove WebSocket server (setup.py install_requires). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
