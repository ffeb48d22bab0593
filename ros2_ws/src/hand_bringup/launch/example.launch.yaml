# Start the simulated Pupin hand. The same file runs with either command:
#   hand launch hand_bringup example.launch.yaml preset:=pupin
#   ros2 launch hand_bringup example.launch.yaml preset:=pupin   (after colcon build)
# See which commands it would run: hand launch -p hand_bringup example.launch.yaml
launch:
  - arg:
      name: namespace
      default: hand
      description: the hand's namespace (hand - /hand; /left_hand for a second hand; a relative one goes under a namespace an includer pushed)
  - arg:
      name: preset
      default: pupin
      description: hand model preset that hand_description builds the model from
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
        - name: preset
          value: $(var preset)
      ros_args: --log-level $(var log_level)
