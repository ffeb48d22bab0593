<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!--
  A subset of the interface package control_msgs as released for ROS 2 Jazzy, built into the
  project venv by ../build_interfaces.py because PyPI serves no wheel of it.
  Upstream: https://github.com/ros-controls/control_msgs (folder control_msgs), branch
  jazzy, release 5.5.0 (the Jazzy 5.x line; these definitions are the same from 5.3.0 on).
  The files under msg/ and action/ hold the upstream definitions field for field (comments
  kept), so their RIHS01 type hashes equal those of Jazzy's ros-jazzy-control-msgs:
    action/FollowJointTrajectory.action  and what it needs: msg/JointTolerance.msg,
                                         msg/JointComponentTolerance.msg
    msg/JointTrajectoryControllerState.msg  (the joint trajectory controller's state)
  The other upstream interfaces are left out to keep the build short; the version number
  is upstream's so that tools comparing versions see the release these files come from.
  Under a system ROS 2 this folder is ignored (../COLCON_IGNORE); Jazzy's own
  ros-jazzy-control-msgs (the full package) is used there.
-->
<package format="3">
  <name>control_msgs</name>
  <version>5.5.0</version>
  <description>
    control_msgs contains base messages and actions useful for
    controlling robots. It provides representations for controller
    setpoints and joint and cartesian trajectories.
    (This build holds FollowJointTrajectory and the messages it needs, and
    JointTrajectoryControllerState.)
  </description>
  <maintainer email="bence.magyar.robotics@gmail.com">Bence Magyar</maintainer>

  <license>BSD-3-Clause</license>

  <url type="website">https://control.ros.org</url>
  <url type="repository">https://github.com/ros-controls/control_msgs</url>
  <author email="sglaser@willowgarage.com">Stuart Glaser</author>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>action_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
