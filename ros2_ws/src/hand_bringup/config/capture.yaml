# Parameters of the skill-capture node (ROS 2 params-file format): coloured markers on a
# human hand in RGB-D images -> human joint angles -> (retarget) robot joint targets.
#   hand run hand_skill_capture capture_node --ros-args --params-file ros2_ws/src/hand_bringup/config/capture.yaml
/**/hand_capture:  # in any namespace (/hand by default)
  ros__parameters:
    retarget: false               # true: also publish /hand/joint_targets
    retarget_file: ""             # empty: config/retarget_pupin.yaml of hand_skill_capture
    calibration_file: ""          # `hand-capture calibrate` output; empty: camera_info
    subject_file: ""              # the subject's skeleton; empty: calibrate at start
    subject_save: ""              # where to write the skeleton calibrated at start
    calibration_flat_frames: 15   # hold the hand flat and still this long
    calibration_motion_frames: 40 # then move the fingers slowly (frames used)
    sync_slop: 0.02               # s between colour and depth stamps
    min_cutoff: 1.5               # Hz, One Euro filter at rest
    beta: 0.3                     # One Euro speed coefficient
    marker_radius: 0.005          # m
    debug_image: true
    min_confidence: 0.3           # tracking confidence (palm seen x skeleton fit) below: no joint targets
