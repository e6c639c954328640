<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcsteer_common</name>
  <version>0.1.0</version>
  <description>Shared pieces of the dcsteer nodes: typed parameter sets from ROS 2 YAML, QoS, diagnostics, the standard main(), the limits every node enforces.</description>
  <maintainer email="dcsteer@example.com">dcsteer developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>dcsteer_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
