"""Sensor preprocessing: pure functions on messages and arrays (filters, sync, frame fixes).

Field repair, clock sync, ordered dispatch, virtual IMU, point filters, scan merging, stamp checks.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "ClockOffset": "clock_sync",
    "ClockSyncOptions": "clock_sync",
    "SampleCollector": "clock_sync",
    "estimate_clock_offsets": "clock_sync",
    "VirtualScanOptions": "cloud_to_scan",
    "cloud_to_scan": "cloud_to_scan",
    "FieldRepair": "field_repair",
    "RepairOptions": "field_repair",
    "repair": "field_repair",
    "FilterChain": "filter_chain",
    "FilterChainOptions": "filter_chain",
    "FilterResult": "filter_chain",
    "DispatchOptions": "ordered_dispatch",
    "OrderedDispatcher": "ordered_dispatch",
    "AdaptiveVoxelFilterOptions": "point_filters",
    "adaptive_voxel_filter": "point_filters",
    "box_filter": "point_filters",
    "ellipse_filter": "point_filters",
    "intensity_filter": "point_filters",
    "polygon_filter": "point_filters",
    "range_filter": "point_filters",
    "voxel_filter": "point_filters",
    "MergedCloud": "scan_merge",
    "MergedScan": "scan_merge",
    "merge_to_cloud": "scan_merge",
    "merge_to_scan": "scan_merge",
    "RangeData": "scan_points",
    "scan_to_range_data": "scan_points",
    "PrescanResult": "sensor_pipeline",
    "SensorOptions": "sensor_pipeline",
    "SensorPipeline": "sensor_pipeline",
    "SensorReport": "sensor_pipeline",
    "plan_stream": "sensor_pipeline",
    "burst_fraction": "stamp_quality",
    "VirtualImu": "virtual_imu",
    "VirtualImuOptions": "virtual_imu",
    "virtual_imu_message": "virtual_imu",
    "ClockLagEstimate": "yaw_rate_lag",
    "YawSignal": "yaw_rate_lag",
    "estimate_lag": "yaw_rate_lag",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
