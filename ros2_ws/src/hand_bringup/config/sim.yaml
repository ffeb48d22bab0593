# Parameters of the simulation node (ROS 2 params-file format).
#   hand run hand_sim sim_node --ros-args --params-file ros2_ws/src/hand_bringup/config/sim.yaml
/**/hand_sim:  # node hand_sim in any namespace (/hand by default; -r __ns:= moves it)
  ros__parameters:
    preset: pupin
    scene: empty
    physics_rate: 0.0         # Hz of sim time (0: the model's own timestep, 1 kHz on the presets)
    publish_rate: 250.0       # Hz of sim time: joint, tendon, actuator states, tip wrenches
    clock_rate: 0.0           # 0: /clock every physics step
    tf_rate: 50.0
    real_time_factor: 1.0     # 0: as fast as possible
