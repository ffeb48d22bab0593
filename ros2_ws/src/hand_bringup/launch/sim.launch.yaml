# The simulated Pupin hand (hand_sim), its tendon controller (hand_control) and, unless
# record:=false, a bag recorder (hand_bag). The same file runs with either command:
#   hand launch hand_bringup sim.launch.yaml scene:=sphere bag:=/tmp/grasp_bag
#   ros2 launch hand_bringup sim.launch.yaml scene:=sphere record:=false   (after colcon build)
# Drive it: hand topic pub --once /hand/joint_targets trajectory_msgs/msg/JointTrajectory ...
# and stop it: hand topic pub --once /hand/estop std_msgs/msg/Bool "{data: true}"
# See the commands it runs: hand launch -p hand_bringup sim.launch.yaml
launch:
  - arg:
      name: namespace
      default: hand
      description: the hand's namespace (hand - /hand; /left_hand for a second hand; a relative one goes under a namespace an includer pushed)
  - arg:
      name: preset
      default: pupin
      description: hand model preset (pupin, dexterous17, human22) or a parameter YAML file
  - arg:
      name: scene
      default: empty
      description: what lies in the palm (empty, sphere, cylinder, box) or a scene YAML file
  - arg:
      name: present
      default: "false"
      description: hold the scene's object in place until /hand/sim/release_object is called (true) or leave it loose (false)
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
      description: the controller follows the simulator's /clock (the recorder logs on wall time, so a bag replays whole across a sim reset)
  - arg:
      name: real_time_factor
      default: "1.0"
      description: sim time per wall time, written with a decimal point (2.0; 0.0 - as fast as possible)
  - arg:
      name: log_level
      default: info
      description: log level of every node (debug, info, warn, error, fatal)
  - node:
      pkg: hand_sim
      exec: sim_node
      name: hand_sim
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/sim.yaml
        - name: preset
          value: $(var preset)
        - name: scene
          value: $(var scene)
        - name: present
          value: $(var present)
        - name: real_time_factor
          value: $(var real_time_factor)
      ros_args: --log-level $(var log_level)
  - node:
      pkg: hand_control
      exec: controller_node
      name: hand_control
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/controller.yaml
        - name: preset
          value: $(var preset)
        - name: use_sim_time
          value: $(var use_sim_time)
      ros_args: --log-level $(var log_level)
  - node:
      if: $(var record)
      pkg: hand_bag
      exec: recorder_node
      name: hand_bag_recorder
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/recorder.yaml
        - name: output
          value: $(var bag)
      ros_args: --log-level $(var log_level)
