# Overrides of controller.yaml for the servo bus (hardware.launch.yaml loads this after it).
#   hand run hand_control controller_node --ros-args --params-file ros2_ws/src/hand_bringup/config/controller.yaml --params-file <this file>
# The bridge's joint states come at the bus cycle rate (~60-80 Hz idle; 30-50 Hz with
# gaps of 70-150 ms measured on a loaded 2-core machine), not the simulator's 250 Hz.
/**/hand_control:
  ros__parameters:
    use_sim_time: false       # the bus runs on wall time
    rate: 100.0               # Hz: above the bus rate, so each fresh state is acted on
                              # without extra updates on the same old state in between
    joint_state_timeout: 0.25 # s: a few missed bus cycles are not yet a stale hand
    frequency: 25.0           # rad/s: the bus's 30-50 Hz states, 1-2 cycles old, carry
                              # 25 (80 in controller.yaml oscillates through the bus)
    min_tension: 1.0          # N: above the bridge's slack_tension (0.3 N), so every
                              # tendon stays taut and its excursion tells the bridge q
