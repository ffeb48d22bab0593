# Parameters of the servo bus emulator (ROS 2 params-file format): the forearm gateway,
# 23 Futaba servos and the MuJoCo hand behind them, for running the bridge without a hand.
#   hand run hand_servo_emulator emulator_node --ros-args --params-file ros2_ws/src/hand_bringup/config/servo_emulator.yaml
/**/hand_servo_emulator:  # in any namespace (/hand by default)
  ros__parameters:
    preset: pupin
    servo_map: ""               # empty: config/servo_map.yaml of hand_servo_bridge
    transport: can              # can (gateway) or serial (RS-485 lines)
    link: /tmp/hand_servo_emulator/can0  # the pseudo-terminal to create
    serve: slcan                # slcan (a pty at link), socketcand (127.0.0.1) or bus
    port: 29536                 # socketcand TCP port on 127.0.0.1
    can_interface: ""
    can_channel: ""
    can_fd: false
    thermal_time_constant: 60.0 # s, servo winding temperature
    seed: 0                     # random seed of the faults
    publish_rate: 50.0          # Hz, truth topics
    diagnostics_period: 0.2     # s
