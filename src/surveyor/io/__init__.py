"""Readers and writers: every reader yields ``core`` messages in time order and counts skips.

Log readers behind ``open_log``, log inspection, TUM/KITTI, g2o, relations, maps, MCAP writer.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "CarmenReader": "carmen",
    "read_g2o": "g2o",
    "read_g2o_2d": "g2o",
    "read_g2o_3d": "g2o",
    "write_g2o": "g2o",
    "LogInfo": "log_info",
    "TopicStats": "log_info",
    "inspect_log": "log_info",
    "suggest_fixes": "log_info",
    "LogReader": "log_reader",
    "TopicInfo": "log_reader",
    "open_log": "log_reader",
    "timed_messages": "log_reader",
    "OccupancyMap": "map_files",
    "read_map": "map_files",
    "write_map": "map_files",
    "write_png": "map_files",
    "trajectory_from_topic": "pose_topic",
    "ReadReport": "read_report",
    "Relations": "relations_file",
    "read_relations": "relations_file",
    "Ros2McapWriter": "ros2_mcap_writer",
    "RosbagReader": "rosbag",
    "ROVER_WHEELS": "rover_dat",
    "RoverDatReader": "rover_dat",
    "read_kitti": "tum",
    "read_tum": "tum",
    "write_kitti": "tum",
    "write_tum": "tum",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
