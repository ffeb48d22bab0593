<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hand_servo_emulator</name>
  <version>0.1.0</version>
  <description>Emulator of the hand's servo bus hardware (forearm gateway, 23 Futaba servos) with the MuJoCo hand behind it.</description>
  <maintainer email="hand-stack@example.org">Hand stack developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hand_runtime</exec_depend>
  <exec_depend>hand_description</exec_depend>
  <!-- the protocol codec, gateway framing and servo map it emulates -->
  <exec_depend>hand_servo_bridge</exec_depend>
  <!-- the plant behind the servos: hand_sim's MuJoCo simulation -->
  <exec_depend>hand_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-can</exec_depend>

  <test_depend>rcl_interfaces</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
