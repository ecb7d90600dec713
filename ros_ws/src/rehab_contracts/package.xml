<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_contracts</name>
  <version>0.1.0</version>
  <description>What every package of the rehabilitation robot stack shares: topic and service names, QoS, step ids, code tables, the parameter table type, diagnostics, the node main, RobotModel and the shared robot models. Imports none of the stack's other packages.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
