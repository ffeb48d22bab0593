<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hand_skill_capture</name>
  <version>0.1.0</version>
  <description>RGB-D marker capture of a human hand: skeleton fit, filtering, retargeting to the robot hand.</description>
  <maintainer email="hand-stack@example.org">Hand stack developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hand_runtime</exec_depend>
  <exec_depend>hand_description</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>hand_sim</test_depend>  <!-- the simulated demonstrator: images with ground truth -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
