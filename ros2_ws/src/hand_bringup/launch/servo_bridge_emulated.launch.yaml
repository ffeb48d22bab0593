# The servo bus bridge on emulated hardware: emulator_node (forearm gateway, 23 Futaba
# servos, the MuJoCo hand) serves an slcan CAN adapter on a pseudo-terminal and
# bridge_node drives it, publishing /hand/joint_states, /hand/tendon_forces,
# /hand/actuator_states and /diagnostics as on the real hand.
#   hand launch hand_bringup servo_bridge_emulated.launch.yaml
#   ros2 launch hand_bringup servo_bridge_emulated.launch.yaml   (after colcon build)
launch:
  - arg:
      name: link
      default: /tmp/hand_servo_emulator/can0
      description: path of the emulated slcan adapter (a pseudo-terminal)
  - arg:
      name: log_level
      default: info
      description: log level of every node (debug, info, warn, error, fatal)
  - node:
      pkg: hand_servo_bridge
      exec: emulator_node
      name: hand_servo_emulator
      output: screen
      param:
        - name: link
          value: $(var link)
      ros_args: --log-level $(var log_level)
  - node:
      pkg: hand_servo_bridge
      exec: bridge_node
      name: hand_servo_bridge
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/servo_bridge.yaml
        - name: can_interface
          value: slcan
        - name: can_channel
          value: $(var link)
      ros_args: --log-level $(var log_level)
