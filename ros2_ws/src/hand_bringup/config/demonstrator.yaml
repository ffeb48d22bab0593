# Parameters of the demonstrator node (ROS 2 params-file format): the human22 hand doing
# a grasp in front of a simulated Kinect v1.
#   hand run hand_sim demonstrator_node --ros-args --params-file ros2_ws/src/hand_bringup/config/demonstrator.yaml
/**/demonstrator:  # in any namespace (/hand by default)
  ros__parameters:
    grasp: cylindrical   # hand grasp names: cylindrical, top, lateral, power, precision, pinch, open; open_close
    loop: true           # false: grasp once and hold
    speed: 1.0           # trajectory speed factor
    distance: 0.75       # m, camera to palm centre (seed 003: 70-80 cm)
    drift: 0.0           # m, amplitude of the hand's slow wander (0: still)
    rate: 30.0           # Hz, frames per second (Kinect v1: 30)
    depth_noise: true    # the Kinect depth model; false: exact depth in mm
    seed: 0              # depth noise seed
    calibration_s: 6.0   # s, flat hand then finger motion before the grasp (0: none, for a capture given subject_file)
