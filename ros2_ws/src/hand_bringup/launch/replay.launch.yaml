# Replay a recorded bag (hand_bag's player_node). By default only the commands are played
# (/hand/joint_targets, /hand/estop) into a fresh simulated hand and controller
# (sim.launch.yaml), which repeat the recorded motion; drive:=false plays the whole bag
# (topics:="" for all) with /clock for viewers such as Foxglove, and starts nothing else.
#   hand launch hand_bringup replay.launch.yaml bag:=/tmp/grasp_bag
#   hand launch hand_bringup replay.launch.yaml bag:=/tmp/grasp_bag drive:=false topics:=""
#   ros2 launch hand_bringup replay.launch.yaml bag:=/tmp/grasp_bag   (after colcon build)
launch:
  - arg:
      name: namespace
      default: hand
      description: the hand's namespace (hand - /hand; /left_hand for a second hand; a relative one goes under a namespace an includer pushed)
  - arg:
      name: bag
      description: bag directory or .mcap file to play
  - arg:
      name: topics
      default: /hand/joint_targets /hand/estop
      description: topics to play, separated by spaces or commas (empty - all)
  - arg:
      name: rate
      default: "1.0"
      description: playback speed factor, written with a decimal point (2.0; 0.0 - as fast as possible)
  - arg:
      name: loop
      default: "false"
      description: start again at the end of the bag
  - arg:
      name: drive
      default: "true"
      description: start the simulated hand and controller that consume the played commands
  - arg:
      name: clock
      default: "0.0"
      description: publish /clock from bag time at this rate, Hz, written with a decimal point (40.0; 0.0 - off; use with drive:=false)
  - arg:
      name: preset
      default: pupin
      description: hand model preset of the driven simulation
  - arg:
      name: wait_for_subscribers
      default: "10.0"
      description: seconds to wait at most, before playing, until every played topic has a subscriber (the driven hand's), so the first commands are not lost to discovery; 0.0 - play at once
  - arg:
      name: start_paused
      default: "false"
      description: start paused; play on a call of the player's ~/resume service (std_srvs/Trigger)
  - arg:
      name: scene
      default: empty
      description: what lies in the driven hand's palm
  - arg:
      name: record
      default: "false"
      description: record the replayed run to a new bag (drive:=true only)
  - arg:
      name: record_bag
      default: ""
      description: bag directory of that recording
  - arg:
      name: use_sim_time
      default: "true"
      description: the driven controller follows the simulator's /clock
  - arg:
      name: log_level
      default: info
      description: log level of every node (debug, info, warn, error, fatal)
  - node:
      pkg: hand_bag
      exec: player_node
      name: hand_bag_player
      namespace: $(var namespace)
      output: screen
      args: $(var bag)  # player_node takes its bag as a command-line argument
      remap:  # the played commands reach the hand in this namespace (for /hand: as recorded)
        - {from: /hand/joint_targets, to: joint_targets}
        - {from: /hand/estop, to: estop}
      param:
        - from: $(find-pkg-share hand_bringup)/config/player.yaml
        - name: topics
          value: "'$(var topics)'"
        - name: rate
          value: $(var rate)
        - name: loop
          value: $(var loop)
        - name: clock
          value: $(var clock)
        - name: wait_for_subscribers
          value: $(var wait_for_subscribers)
        - name: start_paused
          value: $(var start_paused)
      ros_args: --log-level $(var log_level)
  - include:
      if: $(var drive)
      file: $(find-pkg-share hand_bringup)/launch/sim.launch.yaml
      arg:
        - {name: namespace, value: $(var namespace)}
        - {name: preset, value: $(var preset)}
        - {name: scene, value: $(var scene)}
        - {name: record, value: $(var record)}
        - {name: bag, value: $(var record_bag)}
        - {name: use_sim_time, value: $(var use_sim_time)}
        - {name: log_level, value: $(var log_level)}
