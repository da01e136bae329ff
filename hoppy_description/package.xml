<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoppy_description</name>
  <version>0.1.0</version>
  <description>The HOPPY hopping robot's description: URDF, model parameters (config/hoppy.yaml), and the launch files of the project (launch/, installed to share/hoppy_description/launch).</description>
  <maintainer email="hoppy@example.invalid">HOPPY ROS 2 maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- The launch files start hoppy_sim_node, hoppy_driver_node, hoppy_controller_node and
       hoppy (hoppy_cli); they are not declared here because those packages build on this one. -->
  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
