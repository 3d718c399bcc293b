<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP recording, reading, replay and inspection for the terrain-following suite.</description>
  <maintainer email="tf@example.invalid">terrain-following maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>tf_core</exec_depend>
  <exec_depend>tf_ros</exec_depend>
  <!-- No node package: tf-bag regress starts the installed tf_controller_node executable (found
       through the ament index, as ros2 run finds it) and says so when it is missing. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- mcap (the MCAP reader and writer) has no rosdep key of its own; the pip key of mcap-ros2-support
       installs it as that package's dependency. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- rosbags at run time: QoS records and dump, metadata schema and message-definition parser
       (tf_bag.qos, tf_bag.metadata, tf_bag.msgdef), and the CDR decoder of tf-bag report (tf_bag.flight). -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- pip only (no rosdep key): zstandard, for the zstd chunks of the bags (setup.py install_requires);
       lz4 optional, for lz4 chunks of bags written elsewhere. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
