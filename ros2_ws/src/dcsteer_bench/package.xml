<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcsteer_bench</name>
  <version>0.1.0</version>
  <description>The ROS-free closed loop of the graph's cores, its benchmarks (plant, tracking, fail-safe), ARC I's gain search and the robustness sweeps on Dask.</description>
  <maintainer email="dcsteer@example.com">dcsteer developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>dcsteer_common</exec_depend>
  <exec_depend>dcsteer_msgs</exec_depend>
  <exec_depend>dcsteer_control</exec_depend>
  <exec_depend>dcsteer_plant</exec_depend>
  <exec_depend>dcsteer_failsafe</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pyarrow</exec_depend>
  <!-- From PyPI only (no rosdep key): dask[distributed] - pinned in requirements/lock.txt, which scripts/dcsteer installs. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
