"""rosbag2-compatible bags without rosbag2: write (Jazzy: MCAP, metadata v9), read (every bag
Jazzy reads: metadata v1-9, MCAP and sqlite3, split, compressed), record, play, recover.

``schema`` (definitions, type hashes) · ``metadata`` (metadata.yaml) · ``storage`` (one MCAP
or sqlite3 file) · ``writer`` · ``reader`` · ``recorder`` · ``player`` · ``recover`` · ``info``
· ``series`` (numpy series, topic selection). Only ``recorder`` and ``player`` (and ``qos``)
need rclpy.
"""

from tdc_control.bag.metadata import BagError, BagMetadata, TopicInfo
from tdc_control.bag.reader import BagMessage, BagReader
from tdc_control.bag.writer import BagWriter

__all__ = ['BagError', 'BagMessage', 'BagMetadata', 'BagReader', 'BagWriter', 'TopicInfo']
