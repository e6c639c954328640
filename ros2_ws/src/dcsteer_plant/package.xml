<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcsteer_plant</name>
  <version>0.1.0</version>
  <description>The simulated DC steer-by-wire truck (Nhila 2018, chapter 4) and the CAN bridge that replaces it on the truck.</description>
  <maintainer email="dcsteer@example.com">dcsteer developers</maintainer>
  <license>Apache-2.0</license>

  <!-- mypyc compiles the hot modules of the core (setup.py) -->
  <build_depend>python3-mypy</build_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>dcsteer_common</exec_depend>
  <exec_depend>dcsteer_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <!-- From PyPI only (no rosdep key), pinned in requirements/lock.txt, which scripts/dcsteer installs: cantools (the DBC), python-can-remote (the simulated bus on 127.0.0.1), autosar-e2e (the frames' E2E protection). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
