<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hand_control</name>
  <version>0.1.0</version>
  <description>Computed-torque tendon controller (joint targets in, bounded tendon tensions and servo drum angles out), its FollowJointTrajectory action, and the design studies of the hand.</description>
  <maintainer email="hand-stack@example.org">Hand stack developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hand_runtime</exec_depend>
  <exec_depend>hand_description</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>action_msgs</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>hand_sim</test_depend>
  <test_depend>hand_skill_capture</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
