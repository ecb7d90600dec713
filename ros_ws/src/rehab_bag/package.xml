<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rehab_bag</name>
  <version>0.1.0</version>
  <description>Session bags: rosbag2 MCAP writer, streaming reader, typestore, recorder and player nodes.</description>
  <maintainer email="rehab-stack@example.org">rehab stack maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rehab_contracts</exec_depend>
  <exec_depend>rehab_msgs</exec_depend>
  <exec_depend>rosbags</exec_depend>
  <exec_depend>mcap</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
