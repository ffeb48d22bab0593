# Parameters of the computed-torque tendon controller (ROS 2 params-file format).
#   hand run hand_control controller_node --ros-args --params-file ros2_ws/src/hand_bringup/config/controller.yaml
/**/hand_control:  # in any namespace (/hand by default); a bare key matches only /hand_control
  ros__parameters:
    preset: pupin
    use_sim_time: true        # follow the simulator's /clock
    rate: 250.0               # Hz on the node's clock
    mode: computed_torque     # or pd (the PD + gravity baseline)
    frequency: 80.0           # rad/s closed-loop natural frequency
    damping_ratio: 1.0
    approach_speed: 8.0       # rad/s, fastest closing of a tracking error
    approach_lead: 0.5        # drums lead by this fraction of that catch-up speed
    capstan_band: 0.05        # rad: no capstan compensation toward the target inside it
    friction_band: 0.005      # rad: likewise for the joints' Coulomb friction
    min_tension: 0.2          # N, keeps the cables taut
    max_tension: 0.0          # N, 0: the hand's rated tension (89 N)
    servo_lag: -1.0           # s, -1: from the model's servo gains
    compensate_tip_wrench: false
    joint_state_timeout: 0.05 # s
    max_velocity: 3.0         # rad/s for set-point approaches
    max_acceleration: 40.0    # rad/s^2
    max_effort: 0.2           # N m feed-forward limit
    # control_msgs/action/FollowJointTrajectory (~/follow_joint_trajectory), defaults for
    # goals that give no tolerance of their own (0: not checked)
    path_tolerance: 0.0       # rad while moving
    goal_tolerance: 0.05      # rad at the end
    stopped_velocity_tolerance: 0.05  # rad/s at the end
    goal_time: 1.0            # s after the last point to get inside the goal tolerance (0: no limit)
    action_monitor_rate: 20.0 # Hz of feedback
