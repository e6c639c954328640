<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcsteer_bag</name>
  <version>0.1.0</version>
  <description>Recording and replay of the dcsteer graph: the MCAP recorder, the player and the lockstep player, the topic relay, the topic contract's bag checks, CAN log replay, and the report.</description>
  <maintainer email="dcsteer@example.com">dcsteer developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>dcsteer_common</exec_depend>
  <exec_depend>dcsteer_msgs</exec_depend>
  <exec_depend>dcsteer_plant</exec_depend>
  <exec_depend>dcsteer_bench</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- From PyPI only (no rosdep key): mcap, mcap-ros2-support - pinned in requirements/lock.txt, which scripts/dcsteer installs. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
