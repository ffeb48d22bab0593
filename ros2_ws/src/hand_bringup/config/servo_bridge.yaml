# Parameters of the servo bus bridge (ROS 2 params-file format); the wiring is
# hand_servo_bridge's own config/servo_map.yaml (the servo_map parameter picks another).
#   ros2 run hand_servo_bridge bridge_node --ros-args --params-file <this file>
/**/hand_servo_bridge:  # in any namespace (/hand by default)
  ros__parameters:
    transport: can              # can (forearm gateway) or serial (RS-485 adapters)
    can_interface: socketcan    # any python-can interface: socketcan, slcan, pcan, ...
    can_channel: can0
    can_fd: false
    can_bitrate: 0              # 0: leave the adapter as the system set it up
    rate: 0.0                   # 0: as fast as the bus allows
    torque_per_amp: 0.74        # N*m/A, calibrate per servo type (package README)
    drum_inertia: 0.005         # kg*m^2 rotor+gearbox+drum at the drum (pupin servo)
    drum_damping: 0.178         # N*m*s/rad drum drag: 0.89 N*m / 5 rad/s (seed 003)
    drum_friction: 0.0          # N*m Coulomb drag of the gearbox
    estop_mode: "off"           # off (limp) or brake
    watchdog: 0.5               # s
    watchdog_mode: hold         # hold or brake
    link_timeout: 0.1           # s: wait for an answer, beyond two batches' line time
    link_lost_after: 0.5        # s: a segment silent this long has lost its link
    pipeline: -1                # batches queued at the gateway: -1 from the line time (1-4)
    max_consecutive_failures: 3
    error_window: 20
    enable_on_start: true
    diagnostics_period: 0.5
