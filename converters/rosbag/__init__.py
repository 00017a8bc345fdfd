"""ROS 1 `.bag` and ROS 2 bags (sqlite3 / mcap storage) -> MCAP in our contract, read with `rosbags`."""
