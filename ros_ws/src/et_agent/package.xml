<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>et_agent</name>
  <version>0.1.0</version>
  <description>ROS 2 agent node(s) running et_core policies.</description>
  <!-- Must be an address catkin_pkg accepts, or colcon silently drops the ament_python type. -->
  <maintainer email="maintainers@et-transport.dev">ET Transport Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>et_core</exec_depend>
  <exec_depend>et_server</exec_depend>
  <exec_depend>et_ros</exec_depend>
  <exec_depend>et_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
