# Parameters of the bag player (ROS 2 params-file format). Any rosbag2 MCAP bag plays
# (service event topics too); a topic whose type is not installed, or not CDR, is skipped
# with a warning.
#   hand run hand_bag player_node --ros-args --params-file ros2_ws/src/hand_bringup/config/player.yaml -p bag:=<bag>
/**/hand_bag_player:  # in any namespace (/hand by default)
  ros__parameters:
    bag: ""                     # bag directory or .mcap file (replay.launch.yaml sets it)
    rate: 1.0                   # playback speed factor, 0: as fast as possible
    loop: false
    start_offset: 0.0           # s into the bag
    topics: ""                  # empty with no regex: every topic
    regex: ""
    exclude: ""
    clock: 0.0                  # Hz of /clock from bag time, 0: off
    delay: 0.0                  # s after creating the publishers
    wait_for_subscribers: 0.0   # s to wait for a subscriber on every topic
    start_paused: false         # resume with the ~/resume service
