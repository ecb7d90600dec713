<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_tools</name>
  <version>0.1.0</version>
  <description>The rehab CLI: node sets and their runner, the in-process batch runner, graph introspection and benchmarks. The reproduction studies are the rehab_studies package, which the CLI imports only in its study commands.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rehab_msgs</exec_depend>
  <exec_depend>rehab_contracts</exec_depend>
  <exec_depend>rehab_hw_sim</exec_depend>
  <exec_depend>rehab_control</exec_depend>
  <exec_depend>rehab_hmi</exec_depend>
  <exec_depend>rehab_bag</exec_depend>
  <exec_depend>rehab_analysis</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
