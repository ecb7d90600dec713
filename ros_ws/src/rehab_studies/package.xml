<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_studies</name>
  <version>0.1.0</version>
  <description>Research on the stack, not tooling: the reproduction studies of the papers, the claim maps over what the papers leave open, and the batches of independent runs behind them on Dask distributed (an embedded LocalCluster or an existing scheduler), cached by content. Uses rehab_tools' runners; rehab_tools' CLI imports this package only when a study command runs.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rehab_contracts</exec_depend>
  <exec_depend>rehab_tools</exec_depend>
  <exec_depend>rehab_hw_sim</exec_depend>
  <exec_depend>rehab_control</exec_depend>
  <exec_depend>rehab_hmi</exec_depend>
  <exec_depend>rehab_bag</exec_depend>
  <exec_depend>rehab_analysis</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
