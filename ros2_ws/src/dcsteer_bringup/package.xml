<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcsteer_bringup</name>
  <version>0.1.0</version>
  <description>Bringing up the dcsteer graph: launch profiles, the process launcher and the node container, the sim and truck commands, replay through the controllers, the graph's benchmarks and the dcsteer command line.</description>
  <maintainer email="dcsteer@example.com">dcsteer developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>dcsteer_common</exec_depend>
  <exec_depend>dcsteer_msgs</exec_depend>
  <exec_depend>dcsteer_control</exec_depend>
  <exec_depend>dcsteer_plant</exec_depend>
  <exec_depend>dcsteer_failsafe</exec_depend>
  <exec_depend>dcsteer_bag</exec_depend>
  <exec_depend>dcsteer_bench</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <!-- From PyPI only (no rosdep key): mcap, mcap-ros2-support, rosbags - pinned in requirements/lock.txt, which scripts/dcsteer installs. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
