"""rosbag2-compatible (Jazzy, MCAP storage) bags without rosbag2: write, read, record, play.

``schema`` (definitions, type hashes) · ``metadata`` (metadata.yaml v9) · ``writer`` ·
``reader`` · ``recorder`` · ``player`` · ``recover`` · ``info``. Only ``recorder`` and
``player`` (and ``qos``) need rclpy.
"""

from tdc_control.bag.metadata import BagError, BagMetadata, TopicInfo
from tdc_control.bag.reader import BagMessage, BagReader
from tdc_control.bag.writer import BagWriter

__all__ = ['BagError', 'BagMessage', 'BagMetadata', 'BagReader', 'BagWriter', 'TopicInfo']
