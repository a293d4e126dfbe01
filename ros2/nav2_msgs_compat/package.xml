<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nav2_msgs</name>
  <version>1.3.13</version>
  <description>Local re-declaration of the nav2_msgs actions amrdock talks (no PyPI wheel exists): NavigateToPose, DockRobot, UndockRobot, verbatim from Nav2 Jazzy 1.3.13, under the package name nav2_msgs so type names and hashes equal upstream's</description>
  <maintainer email="dev@amrdock.invalid">amrdock</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
