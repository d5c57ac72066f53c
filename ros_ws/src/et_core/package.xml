<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>et_core</name>
  <version>0.1.0</version>
  <description>Pure-Python core of the transport task: configuration, environment dynamics and policies (no ROS imports).</description>
  <!-- The e-mail must be one catkin_pkg accepts: an invalid one (e.g. a@b.c) silently makes
       colcon treat this as a plain Python package instead of ament_python. -->
  <maintainer email="maintainers@et-transport.dev">ET Transport Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- et_core.reproduce (the Ray Tune driver); imported only there -->
  <exec_depend>python3-ray-pip</exec_depend>
  <!-- pymunk: the pushing world of the graph's simulator (et_core.tasks.pushing.world). -->
  <exec_depend>python3-pymunk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
