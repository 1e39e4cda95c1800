"""Geometry, time, message types, transform tree, errors and config: imported by every layer."""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "F32": "arrays",
    "F64": "arrays",
    "I64": "arrays",
    "apply_overrides": "config",
    "apply_profile": "config",
    "closest_keys": "config",
    "config_keys": "config",
    "dump_config": "config",
    "is_user_set": "config",
    "load_config": "config",
    "config_text": "config_docs",
    "profile_data": "config_docs",
    "profile_names": "config_docs",
    "read_comments": "config_docs",
    "render": "config_docs",
    "ConfigError": "errors",
    "InputError": "errors",
    "SurveyorError": "errors",
    "TransformError": "errors",
    "EchoMode": "messages",
    "Imu": "messages",
    "LaserScan": "messages",
    "Message": "messages",
    "NavSatFix": "messages",
    "Odometry": "messages",
    "PointCloud": "messages",
    "PoseStamped": "messages",
    "TransformStamped": "messages",
    "Twist": "messages",
    "WheelState": "messages",
    "select_echo": "messages",
    "PoseGraph3D": "pose_graph_data",
    "PoseGraphFile": "pose_graph_data",
    "Trajectory": "trajectory",
    "TransformTree": "transform_tree",
}
# Submodules exported as themselves: the pose algebra is used as ``se2.compose`` etc.
_MODULES = ("se2", "se3")

__all__ = sorted([*_EXPORTS, *_MODULES])
__getattr__, __dir__ = _attach(__name__, _EXPORTS, _MODULES)
