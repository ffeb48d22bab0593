# The simulated hand with the 2.75 cm sphere of seed 004 in its palm (used by make demo).
#   hand launch hand_bringup demo.launch.yaml
launch:
  - arg:
      name: scene
      default: sphere
      description: what lies in the palm (empty, sphere, cylinder, box or a YAML file)
  - node:
      pkg: hand_sim
      exec: sim_node
      name: hand_sim
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/sim.yaml
        - name: scene
          value: $(var scene)
  - node:
      pkg: hand_control
      exec: controller_node
      name: hand_control
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/controller.yaml
