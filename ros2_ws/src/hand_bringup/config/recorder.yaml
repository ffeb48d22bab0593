# Parameters of the bag recorder (ROS 2 params-file format): rosbag2-compatible MCAP.
#   hand run hand_bag recorder_node --ros-args --params-file ros2_ws/src/hand_bringup/config/recorder.yaml
# The hand's topics (joint_states, joint_targets, estop, /tf, /clock, ...) are subscribed
# at start, so one-shot publishers are recorded; others are found by discovery. The
# selection below applies to both.
/**/hand_bag_recorder:  # in any namespace (/hand by default)
  ros__parameters:
    output: ""              # bag directory; empty: rosbag2_YYYY_MM_DD-HH_MM_SS in the cwd
    topics: ""              # empty with no regex: every topic
    regex: ""
    exclude: "^/camera/"    # images are ~55 MB/s at 30 Hz: record them on purpose only
                            # (then consider compression lz4: zstd of that much takes a good part of a core)
    compression: zstd       # zstd, lz4 or none
    chunk_size: 1048576     # bytes, uncompressed
    max_bag_size: 0         # bytes per file, 0: one file
    max_bag_duration: 0.0   # s per file, 0: one file
    flush_period: 1.0       # s: chunk ended, file fdatasync'd, metadata.yaml replaced atomically:
                            # at most this much is lost if the recorder is killed or the power fails
    discovery_period: 0.5   # s between looks for new topics
    progress_period: 5.0    # s between progress lines, 0: none
    queue_depth: 5000       # messages per topic the recorder may fall behind by
    use_sim_time: false     # log time: receive wall time; true: /clock time, as ros2 bag record
                            # --use-sim-time (a sim reset: warned, log times continue forward)
