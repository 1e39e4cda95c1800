"""surveyor: LiDAR mapping, localization and navigation in Python, without ROS."""

__version__ = "0.1.0"
