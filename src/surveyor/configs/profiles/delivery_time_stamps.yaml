# Profile delivery_time_stamps: the scan stamps are the times the scans were delivered (they come
# in bursts), not the times they were captured. Chosen when more than input.burst_threshold of the
# scan stamps come in bursts; `--profile none` maps without it, `--set` overrides any key here.
input:
  odometry_constraints: false  # odometry at a delivery time predicts a scan well enough, but as a stiff graph edge it bends the map
  fuse_imu: false  # the IMU filter needs capture times: at delivery times it would gate most wheel steps away
local_slam:
  least_squares:
    translation_weight: 3.0  # weaker pull toward the prediction, itself off by the delivery delay
    rotation_weight: 10.0  # weaker pull toward the predicted heading, for the same reason
  odometry_doubt_distance: .inf  # no pose-only rival: past motion at delivery times is off in time as much as odometry
  rotation_doubt_angle: .inf  # no heading doubt: the odometry heading at a delivery time can be off by tens of degrees in turns
  without_odometry:
    prediction_damping: 0.5  # half the last matched motion: consecutive delivery-time steps zigzag, so repeating the last one overshoots
    late_scans: true  # a blind match far behind the last pose is a scan delivered late: keep it out of the prediction chain
