<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!--
  The interface package tf2_msgs of ROS 2 Jazzy, built into the project venv by
  ../build_interfaces.py because PyPI serves no wheel of it.
  Upstream: https://github.com/ros2/geometry2 (folder tf2_msgs), branch jazzy, release
  0.36.4 (commit 646342c6164e837d69460e3d28e7a025396544f6). msg/, srv/ and action/ hold the
  upstream definitions byte for byte, so the RIHS01 type hashes equal real Jazzy's. Only
  this build description is ours: upstream's linter tests and the ros1_bridge mapping rule
  are left out. Under a system ROS 2 this folder is ignored (../COLCON_IGNORE); Jazzy's own
  ros-jazzy-tf2-msgs is used there.
-->
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>
    tf2_msgs
  </description>

  <maintainer email="alejandro@openrobotics.org">Alejandro Hernandez Cordero</maintainer>
  <maintainer email="clalancette@openrobotics.org">Chris Lalancette</maintainer>

  <license>BSD</license>
  <url type="website">http://www.ros.org/wiki/tf2_msgs</url>
  <url type="repository">https://github.com/ros2/geometry2</url>

  <author>Eitan Marder-Eppstein</author>
  <author email="tfoote@osrfoundation.org">Tully Foote</author>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
