"""Interface contract of the SST suite (topic names, QoS, frames, message/numpy conversions) and MCAP rosbag2 recording and replay."""
