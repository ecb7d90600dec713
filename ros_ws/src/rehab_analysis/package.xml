<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_analysis</name>
  <version>0.1.0</version>
  <description>Session analysis from bags: tracking and torque indices, streaming accumulators, segments, reports and comparisons.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rehab_contracts</exec_depend>
  <exec_depend>rehab_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
