<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoppy_cli</name>
  <version>0.1.0</version>
  <description>The hoppy command: run, sim, launch, record, analyze, fake-mcu.</description>
  <maintainer email="hoppy@example.invalid">HOPPY ROS 2 maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>hoppy_description</depend>
  <depend>hoppy_sim_node</depend>
  <depend>hoppy_controller_node</depend>
  <depend>hoppy_driver_node</depend>
  <exec_depend>hoppy_msgs</exec_depend>
  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
