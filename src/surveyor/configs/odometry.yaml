# surveyor: default configuration of the odometry job (`surveyor odometry`), wheel + IMU (+ GPS) Kalman fusion.
# Every option is listed with its default value; a config file passed to the job needs only the keys it changes.
# `--set key.path=value` overrides any key on the command line, e.g. `--set filter.kind=ukf`.
# `surveyor config show` prints the effective values (these defaults, then the config file, then the overrides).
# Noise figures are one standard deviation; process noises are per √s (a prediction of dt s adds σ²·dt).

input:  # which topics feed the filters and how wheel messages are read
  odom_topic: null  # Odometry or WheelState topic; null: the first Odometry topic, else the wheel topic
  imu_topic: null  # Imu topic; null: the first Imu topic
  gps_topic: null  # NavSatFix topic; null: the first NavSatFix topic
  pose_topic: null  # absolute poses (SLAM / localization) for the global filter; null: none (never auto-detected)
  wheel_source: auto  # Odometry → wheel measurement: twist, pose_delta (pose change / Δt); auto: twist unless zero while moving
  reorder_window: 0.1  # s (stamp time): messages are re-sorted by header stamp within this window
  wheel_timing: auto  # when a wheel reading applies: instant (its stamp), interval (mean since the last); auto: per source
  wheel_integrator: exact  # integration of WheelState logs (ticks / speed + steering): euler, rk2 or exact

filter:  # the Kalman filter the measurements are fused in
  kind: ekf  # ekf (extended) or ukf (unscented Kalman filter)
  estimate_accel: false  # add a longitudinal acceleration state (m/s²) to the constant-velocity model
  estimate_gyro_bias: false  # add a gyro-bias state (rad/s); imu.rest_bias is the default way to remove the bias
  max_step: 0.05  # s, longest single prediction step (longer gaps are predicted in several)
  ukf_alpha: 1.0  # UKF sigma-point spread alpha (scaled unscented transform, 0 < alpha ≤ 1)
  ukf_beta: 2.0  # UKF prior-distribution parameter beta (2: optimal for a Gaussian)
  ukf_kappa: 0.0  # UKF secondary scaling kappa (alpha 1, kappa 0: points at ±√n σ)

fuse:  # which inputs the filters use (each still needs its topic in the log)
  wheel_speed: true  # fuse the wheel forward speed
  wheel_yaw_rate: auto  # fuse the wheel yaw rate; auto: only while no IMU yaw rate came within imu_timeout
  imu_timeout: 0.5  # s without an IMU yaw rate after which the wheel yaw rate is fused (wheel_yaw_rate: auto)
  imu_yaw_rate: true  # fuse the gyro yaw rate (about the IMU's up axis)
  imu_orientation: false  # fuse the yaw of the IMU orientation (relative to its first)
  zero_velocity: true  # at rest (wheel |v|, |ω| below the noise.zero_* thresholds) fuse a zero yaw rate
  gps: false  # fuse GPS fixes (global map → odom filter only)
  pose: true  # fuse absolute poses from input.pose_topic (global filter only)

process_noise:  # model error, 1σ per √s (white-noise densities): a prediction of dt s adds σ²·dt
  position: 0.1  # m/√s, model error of the xy prediction (wheel scale and slip errors)
  heading: 0.005  # rad/√s, model error of the heading prediction
  velocity: 1.0  # m/s/√s, unmodelled acceleration
  yaw_rate: 1.0  # rad/s/√s, unmodelled yaw acceleration
  accel: 2.0  # m/s²/√s, drift of the acceleration state (filter.estimate_accel)
  gyro_bias: 0.0001  # rad/s/√s, random walk of the gyro-bias state (filter.estimate_gyro_bias)

initial_std:  # 1σ uncertainty of the initial state (the odom frame starts where odometry starts)
  position: 0.01  # m
  heading: 0.01  # rad
  velocity: 1.0  # m/s
  yaw_rate: 1.0  # rad/s
  accel: 1.0  # m/s² (filter.estimate_accel)
  gyro_bias: 0.01  # rad/s (filter.estimate_gyro_bias)

noise:  # measurement noise, 1σ, used when a message carries no (or an all-zero) covariance
  wheel_speed: 0.05  # m/s, wheel forward speed
  wheel_yaw_rate: 0.1  # rad/s, wheel yaw rate (large on purpose: skid-steer wheels misreport turns)
  imu_yaw_rate: 0.01  # rad/s, gyro yaw rate
  imu_yaw: 0.05  # rad, yaw of the IMU orientation (relative to its first)
  gps_position: 2.0  # m, GPS position per axis, for fixes without a covariance
  pose_position: 0.1  # m, absolute pose position (input.pose_topic)
  pose_heading: 0.05  # rad, absolute pose heading (input.pose_topic)
  zero_yaw_rate: 0.002  # rad/s, the zero-yaw-rate pseudo-measurement fused at rest
  zero_speed_threshold: 0.01  # m/s, wheel |v| below which the robot counts as at rest
  zero_yaw_rate_threshold: 0.02  # rad/s, wheel |ω| below which the robot counts as at rest

gate:  # outlier gate: a measurement beyond a chi-squared quantile of its Mahalanobis distance is rejected
  enabled: true  # reject outlying measurements
  probability: 0.999  # probability: the chi-squared quantile used as the gate threshold
  kinds: null  # types gated (wheel, wheel_delta, imu_yaw_rate, imu_yaw, gps, pose, zero_velocity); null: all
  max_consecutive_rejections: 50  # rejections in a row after which one is let through (0: never)

imu:  # IMU handling: its up axis and the gyro bias
  up_axis: auto  # IMU axis pointing up (x, y, z, -x, -y, -z); auto: mean accelerometer direction
  gravity_samples: 30  # messages averaged to find the up axis (up_axis: auto)
  rest_bias: true  # subtract the gyro bias measured while the wheels stand still (running mean)
  rest_bias_min_samples: 10  # gyro samples at rest needed before the bias is applied
  quiet_window: 0.5  # s, length of a quiet stretch whose gyro samples also give the bias
  quiet_gyro_std: 0.01  # rad/s, gyro spread below which a stretch is quiet
  quiet_accel_std: 0.05  # m/s², accelerometer spread below which a stretch is quiet
  quiet_max_wheel_yaw_rate: 0.02  # rad/s, mean wheel |ω| below which a stretch is straight (0: standstill only)

gps:  # GPS fixes: ENU origin, filtering, start of the global filter
  origin: null  # ENU origin [latitude, longitude (deg), altitude (m)]; null: the first good fix
  min_status: 0  # fixes with a status below this are dropped (-1 = no fix, 0 = fix)
  max_horizontal_std: 10.0  # m, fixes with a larger horizontal 1σ are dropped
  use_message_covariance: true  # use a fix's own covariance when it has one (else noise.gps_position)
  init_distance: 5.0  # m the GPS track must spread before the global filter starts (heading from an SE(2) fit)
  antenna_offset: [0.0, 0.0]  # [x, y] of the GPS antenna in base_link, m

compare:  # comparison of the trajectories with the GPS track (logs with GPS)
  alignment: se2  # how trajectories are put into ENU: se2 (best rigid fit), given (transform), none
  transform: [0.0, 0.0, 0.0]  # [x (m), y (m), yaw (rad)] mapping the trajectory into ENU (alignment: given)
  max_time_gap: 0.5  # s, longest gap between poses interpolated over to pair a fix

wheels:  # wheel geometry for logs with raw WheelState messages only (default: the simulator's robot)
  wheel_radius: 0.1  # m, wheel radius
  half_track: 0.25  # m, half the distance between the left and right wheels
  ticks_per_rev: 2048  # encoder counts per wheel revolution
  wheelbase: 1.0  # m, rear axle to front axle (Ackermann)
  left_scale: 1.0  # calibration factor on the left wheel's travel
  right_scale: 1.0  # calibration factor on the right wheel's travel
  ticks_wrap: null  # modulus of the encoder counter (e.g. 65536); null: it never wraps
