"""rosbag2-compatible MCAP bags: write, read, reindex, record, play and inspect.

ROS-free except where ROS is the point: the recorder and player nodes, and deserialising to
rclpy message objects, import rclpy lazily.
"""

from tf_bag.errors import BagError
from tf_bag.metadata import BagMetadata, FileInfo, TopicInfo
from tf_bag.qos import QosProfile
from tf_bag.writer import Writer

__all__ = ["BagError", "BagMetadata", "FileInfo", "QosProfile", "TopicInfo", "Writer"]
