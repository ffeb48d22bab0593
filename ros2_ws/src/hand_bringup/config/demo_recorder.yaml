# The demo's recorder (ROS 2 params-file format), on top of recorder.yaml: the capture's
# debug image is ~20 MB/s of rgb8, and the demo's bags need only what it measures.
#   hand run hand_bag recorder_node --ros-args --params-file ros2_ws/src/hand_bringup/config/recorder.yaml --params-file ros2_ws/src/hand_bringup/config/demo_recorder.yaml
/**/hand_bag_recorder:  # in any namespace (/hand by default)
  ros__parameters:
    exclude: "^/camera/|/capture/debug_image$"   # the camera images and the debug image
