<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>et_graph</name>
  <version>0.1.0</version>
  <description>The launch-free orchestrator library: starts the graph's nodes as processes, runs episodes, reads recordings back.</description>
  <!-- Must be an address catkin_pkg accepts, or colcon silently drops the ament_python type. -->
  <maintainer email="maintainers@et-transport.dev">ET Transport Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>et_core</exec_depend>
  <exec_depend>et_interfaces</exec_depend>
  <exec_depend>et_sim</exec_depend>
  <exec_depend>et_server</exec_depend>
  <exec_depend>et_agent</exec_depend>
  <exec_depend>et_ros</exec_depend>
  <!-- robot mode (et_graph.robots, et_graph.rig) and replay (et_graph.replay) -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- graph parity (et_graph.parity) evaluates offline beside the graph -->
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- launch/sim_graph.launch.py (apt and Docker installs; not on PyPI, so not in the venv) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
