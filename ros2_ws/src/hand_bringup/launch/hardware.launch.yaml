# The real hand: the servo bus bridge (hand_servo_bridge) in place of the simulator, the
# tendon controller and, unless record:=false, a bag recorder; on the same topics as
# sim.launch.yaml. With emulated:=true the bridge drives hand_servo_emulator's emulator_node
# (forearm gateway, 23 Futaba servos, the MuJoCo hand) on an slcan adapter it serves on a
# pseudo-terminal.
#   hand launch hand_bringup hardware.launch.yaml can_interface:=socketcan can_channel:=can0
#   hand launch hand_bringup hardware.launch.yaml emulated:=true
#   ros2 launch hand_bringup hardware.launch.yaml emulated:=true   (after colcon build)
# Bus settings: config/servo_bridge.yaml; servo wiring: hand_servo_bridge's own
# config/servo_map.yaml.
launch:
  - arg:
      name: namespace
      default: hand
      description: the hand's namespace (hand - /hand; /left_hand for a second hand; a relative one goes under a namespace an includer pushed)
  - arg:
      name: preset
      default: pupin
      description: hand model preset the controller (and emulator) build the hand from
  - arg:
      name: emulated
      default: "false"
      description: drive the servo emulator instead of a real servo bus
  - arg:
      name: can_interface
      default: socketcan
      description: python-can interface of the real bus (socketcan, slcan, pcan, ...)
  - arg:
      name: can_channel
      default: can0
      description: python-can channel of the real bus
  - arg:
      name: link
      default: /tmp/hand_servo_emulator/can0
      description: emulated:=true - path of the emulator's slcan adapter (a pseudo-terminal)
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
      default: "false"
      description: follow a /clock (the hardware runs on wall time)
  - arg:
      name: log_level
      default: info
      description: log level of every node (debug, info, warn, error, fatal)
  - node:
      if: $(var emulated)
      pkg: hand_servo_emulator
      exec: emulator_node
      name: hand_servo_emulator
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/servo_emulator.yaml
        - name: preset
          value: $(var preset)
        - name: link
          value: $(var link)
      ros_args: --log-level $(var log_level)
  - node:
      if: $(var emulated)
      pkg: hand_servo_bridge
      exec: bridge_node
      name: hand_servo_bridge
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/servo_bridge.yaml
        - name: can_interface
          value: slcan
        - name: can_channel
          value: $(var link)
        - name: use_sim_time
          value: $(var use_sim_time)
      ros_args: --log-level $(var log_level)
  - node:
      unless: $(var emulated)
      pkg: hand_servo_bridge
      exec: bridge_node
      name: hand_servo_bridge
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/servo_bridge.yaml
        - name: can_interface
          value: $(var can_interface)
        - name: can_channel
          value: $(var can_channel)
        - name: use_sim_time
          value: $(var use_sim_time)
      ros_args: --log-level $(var log_level)
  - node:
      pkg: hand_control
      exec: controller_node
      name: hand_control
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/controller.yaml
        - from: $(find-pkg-share hand_bringup)/config/controller_hardware.yaml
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
