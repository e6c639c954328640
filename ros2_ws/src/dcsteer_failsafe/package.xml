<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcsteer_failsafe</name>
  <version>0.1.0</version>
  <description>The rear-axle fail-safe supervisor (Nhila 2018, chapter 6).</description>
  <maintainer email="dcsteer@example.com">dcsteer developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>dcsteer_common</exec_depend>
  <exec_depend>dcsteer_control</exec_depend>
  <exec_depend>dcsteer_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
