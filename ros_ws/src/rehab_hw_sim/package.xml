<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_hw_sim</name>
  <version>0.1.0</version>
  <description>Simulated rehabilitation robot and patient: Pinocchio forward dynamics, patient model, sensors and the hardware safety layer, as a plant node.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rehab_contracts</exec_depend>
  <exec_depend>rehab_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
