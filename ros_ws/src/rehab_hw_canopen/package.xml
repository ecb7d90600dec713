<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_hw_canopen</name>
  <version>0.1.0</version>
  <description>A CANopen (CiA 402) hardware component for the plant (python-can + canopen), and emulated CiA 402 drives whose motor is the simulated plant, for tests and demos on a virtual bus.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rehab_contracts</exec_depend>
  <exec_depend>rehab_hw_sim</exec_depend>
  <exec_depend>rehab_control</exec_depend>
  <exec_depend>rehab_analysis</exec_depend>
  <exec_depend>rehab_tools</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
