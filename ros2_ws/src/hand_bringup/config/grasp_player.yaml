# Parameters of the grasp player (ROS 2 params-file format): a recorded grasp from the
# grasp library as /hand/joint_targets.
#   hand run hand_skill_capture grasp_player_node --ros-args --params-file ros2_ws/src/hand_bringup/config/grasp_player.yaml
/**/grasp_player:  # in any namespace (/hand by default)
  ros__parameters:
    grasp: cylindrical  # a library name or a .yaml path
    library: ""         # empty: $HAND_GRASP_LIBRARY or ~/.local/share/hand_skill_capture/grasps
    rate: 30.0          # targets per second, Hz
    loop: false         # false: hold the last posture
    robot: pupin        # preset whose joint limits clamp the targets
