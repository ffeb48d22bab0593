<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hand_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, configuration and the hand command.</description>
  <maintainer email="hand-stack@example.org">Hand stack developers</maintainer>
  <license>Apache-2.0</license>

  <!-- the hand command: rclpy and the interfaces its tools use -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>hand_runtime</exec_depend>
  <exec_depend>hand_description</exec_depend>
  <exec_depend>hand_sim</exec_depend>
  <exec_depend>hand_control</exec_depend>
  <exec_depend>hand_bag</exec_depend>
  <exec_depend>hand_skill_capture</exec_depend>
  <!-- hardware.launch.yaml runs the bridge, and with emulated:=true the emulator -->
  <exec_depend>hand_servo_bridge</exec_depend>
  <exec_depend>hand_servo_emulator</exec_depend>
  <!-- ros2 launch of the launch files under a sourced ROS 2 (hand launch reads them itself) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_yaml</exec_depend>
  <!-- hand grasp / hand teleop -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>tmux</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
