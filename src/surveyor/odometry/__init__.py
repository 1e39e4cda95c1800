"""Odometry and fusion: wheel kinematics, IMU, EKF/UKF, the pose extrapolator SLAM uses.

Wheel odometers, IMU mechanization, GPS in ENU, the REP 105 filters and the fusion run over a log.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "PlanarEKF": "ekf",
    "make_filter": "ekf",
    "FusedOdometer": "fused_odometer",
    "FusionConfig": "fusion_config",
    "FusionResult": "fusion_run",
    "fuse_messages": "fusion_run",
    "FusionTopics": "fusion_topics",
    "detect_topics": "fusion_topics",
    "ChiSquaredGate": "gating",
    "GpsToEnu": "gps_enu",
    "GpsTrack": "gps_enu",
    "fixes_to_enu": "gps_enu",
    "imu_aided_trajectory": "imu_aided",
    "imu_arrays": "imu_mechanization",
    "integrate_orientation": "imu_mechanization",
    "mechanize": "imu_mechanization",
    "yaw_from_imu": "imu_mechanization",
    "OdometryBuffer": "odometry_buffer",
    "PoseExtrapolator": "pose_extrapolator",
    "ReorderBuffer": "reorder_buffer",
    "Rep105Fusion": "rep105_fusion",
    "RestGyroBias": "rest_gyro_bias",
    "PlanarUKF": "ukf",
    "WheelOdometer": "wheel_odometry",
    "integrate_wheel_states": "wheel_odometry",
    "WheelParams": "wheel_params",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
