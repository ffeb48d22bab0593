# Skill capture into the robot: a camera (the simulated demonstrator, or a real RGB-D
# camera on /camera/rgb/image_raw, /camera/depth_registered/image_raw and
# /camera/rgb/camera_info), the capture node retargeting the human hand onto the robot's
# /hand/joint_targets, and the simulated hand with its controller and recorder
# (sim.launch.yaml; sim:=false for none, e.g. with hardware.launch.yaml running).
# Without subject:=<skeleton.yaml> the capture node calibrates the subject at start (hold
# the hand flat, then move the fingers): the demonstrator does that first, for
# calibration_s (6 s), then grasps; targets follow 5-9 s after the start. With a subject,
# pass calibration_s:=0.0 too (the demonstrator then grasps at once).
#   hand launch hand_bringup capture.launch.yaml grasp:=cylindrical
#   hand launch hand_bringup capture.launch.yaml grasp:=precision subject:=subject.yaml calibration_s:=0.0
#   hand launch hand_bringup capture.launch.yaml demonstrator:=false   (a real camera)
#   ros2 launch hand_bringup capture.launch.yaml record:=false   (after colcon build)
launch:
  - arg:
      name: namespace
      default: hand
      description: the hand's namespace (hand - /hand; /left_hand for a second hand; a relative one goes under a namespace an includer pushed)
  - arg:
      name: grasp
      default: cylindrical
      description: what the demonstrator does (the names of hand grasp - cylindrical, top, lateral, power, precision, pinch, open - or open_close; prehensile = power)
  - arg:
      name: subject
      default: ""
      description: the subject's skeleton YAML (empty - calibrate at start - hold the hand flat, then move the fingers)
  - arg:
      name: calibration_s
      default: "6.0"
      description: the demonstrator's calibration phase before the grasp, s (flat hand, then finger motion); 0 - none, when subject is given
  - arg:
      name: demonstrator
      default: "true"
      description: the simulated demonstrator camera; false - a real camera publishes /camera/...
  - arg:
      name: loop
      default: "true"
      description: the demonstrator repeats the grasp (false - grasps once and holds)
  - arg:
      name: sim
      default: "true"
      description: also start the simulated hand, controller and recorder (sim.launch.yaml)
  - arg:
      name: preset
      default: pupin
      description: robot hand preset
  - arg:
      name: scene
      default: empty
      description: what lies in the robot's palm (empty, sphere, cylinder, box or a YAML file)
  - arg:
      name: record
      default: "true"
      description: record every topic but the camera images to an MCAP bag
  - arg:
      name: bag
      default: ""
      description: bag directory to record to (empty - rosbag2_YYYY_MM_DD-HH_MM_SS here)
  - arg:
      name: use_sim_time
      default: "true"
      description: the controller follows the simulator's /clock (the recorder logs on wall time)
  - arg:
      name: log_level
      default: info
      description: log level of every node (debug, info, warn, error, fatal)
  - node:
      if: $(var demonstrator)
      pkg: hand_sim
      exec: demonstrator_node
      name: demonstrator
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/demonstrator.yaml
        - name: grasp
          value: $(var grasp)
        - name: loop
          value: $(var loop)
        - name: calibration_s
          value: $(var calibration_s)
      ros_args: --log-level $(var log_level)
  - node:
      pkg: hand_skill_capture
      exec: capture_node
      name: hand_capture
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/capture.yaml
        - name: retarget
          value: true
        - name: subject_file
          value: "'$(var subject)'"
      ros_args: --log-level $(var log_level)
  - include:
      if: $(var sim)
      file: $(find-pkg-share hand_bringup)/launch/sim.launch.yaml
      arg:
        - {name: namespace, value: $(var namespace)}
        - {name: preset, value: $(var preset)}
        - {name: scene, value: $(var scene)}
        - {name: record, value: $(var record)}
        - {name: bag, value: $(var bag)}
        - {name: use_sim_time, value: $(var use_sim_time)}
        - {name: log_level, value: $(var log_level)}
