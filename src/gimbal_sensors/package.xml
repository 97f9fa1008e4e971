<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gimbal_sensors</name>
  <version>0.1.0</version>
  <description>Rate gyro and rate pick-off sensor models for the two-axis gimbal; gyro node.</description>
  <maintainer email="gimbal-sim@example.com">gimbal_sim team</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>gimbal_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
