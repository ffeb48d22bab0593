"""hand_bag: record topics to MCAP (rosbag2 layout) and play MCAP bags onto the topics."""
