# surveyor: default configuration of the mapping job (`surveyor map`), 2D SLAM in the manner of Cartographer.
# Every option is listed with its default value; a config file passed to the job needs only the keys it changes.
# `--set key.path=value` overrides any key on the command line, e.g. `--set local_slam.submaps.num_range_data=60`.
# `surveyor config show` prints the effective values: these defaults, then the profile chosen for the log (if any),
# then the config file, then the overrides.

input:  # which topics and frames the job reads, and how odometry enters
  scan_topic: null  # LaserScan topic to map; null: the first LaserScan topic
  odom_topic: null  # Odometry topic; null: the first Odometry topic
  use_odometry: true  # use wheel odometry for the pose prediction (false: laser only)
  tracking_frame: base_link  # frame whose trajectory is estimated (scans, and odometry of another body frame, are moved onto it through the log's TF)
  echo: first  # return used of multi-echo laser beams: first, last or strongest
  odometry_wait_seconds: 1.0  # s (log time) a scan waits for odometry covering its stamp before going on without
  start: null  # s after the log's first stamp from which messages are used; null: from the beginning
  end: null  # s after the log's first stamp up to which messages are used; null: to the end
  odometry_constraints: true  # odometry constraints between consecutive nodes in the pose graph
  burst_threshold: 0.1  # fraction of scan stamps in bursts above which they are taken as delivery times: chooses delivery_time_stamps
  sparse_step_threshold: 0.2  # m, median odometry distance between moving scans above which they count as sparse: chooses sparse_scans
  sparse_turn_threshold: 0.08726646259971647  # rad (5°), median odometry turn between moving scans above which they count as sparse
  few_returns_threshold: 0.5  # median share of a scan's beams with a return under which most rays find nothing: chooses few_returns
  odometry_led_trial: false  # map the log a second time with the odometry_led profile over the chosen one, and keep the map with more loop closures per search (sparse_scans sets it)
  start_poses: {}  # known starts of later trajectories, K: [x, y, yaw] in the first trajectory's start frame; the others are searched for
  split: 1  # trajectories the log is cut into (equal durations): local SLAM afresh at each cut, no odometry across, start pose unknown and searched for
  odometry_time_offset: auto  # s added to the odometry stamps; auto: estimated from the matched scans as the log goes on
  odometry_lag:  # estimate of the odometry stamp lag (odometry_time_offset: auto) from scan-matched headings
    max_lag: 0.5  # s, candidate lags searched on both sides of zero
    step: 0.005  # s, spacing of the candidate lags
    min_turning: 3.0  # rad of turning (summed over the window) needed before the lag is observable
    min_scans: 100  # scans matched before the first estimate (and between estimates until then)
    window_scans: 1000  # scans (the most recent) each estimate uses
    every_scans: 250  # scans between re-estimates
    min_improvement: 0.1  # fraction: a new lag is adopted only when it lowers the misfit cost this much
    outlier: 0.05  # rad, heading-increment disagreement above which an increment is a failure, not lag
  wheels: null  # wheel geometry (odometry.yaml's wheels keys) for wheel-tick logs with no Odometry topic; null: the reader's robot
  fuse_imu: true  # logs with an IMU: fuse it with the wheel odometry for the pose prediction; without odometry its gyro turns the prediction
  fusion:  # IMU + wheel odometry fusion behind the prediction (odometry.yaml's keys; only its odom filter runs)
    input:  # which topics feed the filters and how wheel messages are read
      odom_topic: null  # not used by mapping (input.odom_topic is)
      imu_topic: null  # not used by mapping (it fuses the first Imu topic)
      gps_topic: null  # not used by mapping (GPS is fused by `surveyor odometry` only)
      pose_topic: null  # not used by mapping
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
      gps: false  # not used by mapping (global filter only)
      pose: true  # not used by mapping (global filter only)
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
    gps:  # not used by mapping (GPS is fused by `surveyor odometry` only)
      origin: null  # ENU origin [latitude, longitude (deg), altitude (m)]; null: the first good fix
      min_status: 0  # fixes with a status below this are dropped (-1 = no fix, 0 = fix)
      max_horizontal_std: 10.0  # m, fixes with a larger horizontal 1σ are dropped
      use_message_covariance: true  # use a fix's own covariance when it has one (else noise.gps_position)
      init_distance: 5.0  # m the GPS track must spread before the global filter starts (heading from an SE(2) fit)
      antenna_offset: [0.0, 0.0]  # [x, y] of the GPS antenna in base_link, m
    compare:  # not used by mapping (GPS comparison of `surveyor odometry`)
      alignment: se2  # how trajectories are put into ENU: se2 (best rigid fit), given (transform), none
      transform: [0.0, 0.0, 0.0]  # [x (m), y (m), yaw (rad)] mapping the trajectory into ENU (alignment: given)
      max_time_gap: 0.5  # s, longest gap between poses interpolated over to pair a fix
    wheels:  # not used by mapping (input.wheels, else the reader's robot, replaces it)
      wheel_radius: 0.1  # m, wheel radius
      half_track: 0.25  # m, half the distance between the left and right wheels
      ticks_per_rev: 2048  # encoder counts per wheel revolution
      wheelbase: 1.0  # m, rear axle to front axle (Ackermann)
      left_scale: 1.0  # calibration factor on the left wheel's travel
      right_scale: 1.0  # calibration factor on the right wheel's travel
      ticks_wrap: null  # modulus of the encoder counter (e.g. 65536); null: it never wraps

sensors:  # everything between the log reader and SLAM: field repair, clock sync, ordering, virtual IMU
  clock:  # sensor clock offsets to the reference sensor, added to each topic's stamps
    method: auto  # auto, first (first messages simultaneous), receive (recorder clock), motion (yaw rates), none
    reference_topic: null  # topic whose clock every topic is put on; null: the (first) LaserScan topic
    offsets: {}  # known offsets, topic: s added to its stamps, used as given
    max_lag_s: 2.0  # s, motion: correction searched ± this around the coarse estimate
    same_clock_tolerance_s: 1.0  # s, auto: a topic whose first stamp is this close to the reference's shares its clock
    motion_grid_s: 0.005  # s, motion: resampling period of the yaw-rate signals
    motion_smoothing_s: 0.1  # s, motion: span of the central difference giving yaw rates
    min_correlation: 0.5  # motion: normalized correlation (0-1) the peak must exceed
    min_yaw_rate_std: 0.05  # rad/s, motion: yaw-rate spread needed (the robot must turn)
    min_overlap_s: 10.0  # s, motion: common signal length needed
    max_halves_disagreement_s: 0.02  # s, motion: the offsets of the two halves of the log must agree this well
    receive_zero_s: 1.0e-06  # s: |stamp − receive| below this counts as receive = stamp (no receive information)
  dispatch:  # ordered dispatch: messages released in stamp order
    reorder_window_s: 0.5  # s (data time) messages are held to put them back in stamp order
    silent_timeout_s: 2.0  # s (data time) of silence after which a stream stops holding the others back
    max_jump_s: 60.0  # s: a stamp this far ahead of its stream waits for confirmation (corrupt stamps)
  repair:  # repair of message fields that SLAM would reject or misuse
    frame_ids: {}  # topic: frame id its messages always get
    default_frame_ids:  # message kind: frame id given to its messages with an empty one
      Imu: imu_link  # frame id of Imu messages with an empty one
      LaserScan: laser  # frame id of LaserScan messages with an empty one
      PointCloud: lidar  # frame id of PointCloud messages with an empty one
      Odometry: odom  # frame id of Odometry messages with an empty one
      NavSatFix: gps  # frame id of NavSatFix messages with an empty one
      Twist: base_link  # frame id of Twist messages with an empty one
      WheelState: base_link  # frame id of WheelState messages with an empty one
      PoseStamped: map  # frame id of PoseStamped messages with an empty one
    zero_stamps: receive  # header stamp 0: receive (take the log receive time), drop or keep
    bad_ranges: nan  # NaN / negative ranges become: nan (no return, not free space), inf (free to max range), keep
    navsat_covariance: [4.0, 4.0, 16.0]  # [east, north, up] variances, m², for GPS fixes without one; null: leave them
    duplicates: drop  # a message with a recent stamp of its stream: drop, nudge (1 µs later) or keep
  virtual_imu:  # gravity-only IMU messages where a real IMU is missing or dead
    enabled: 'off'  # auto (fill silences and dead readings), on (replace the IMU throughout), off
    topic: null  # IMU topic; null: the log's IMU topic, else /imu
    frame_id: imu_link  # frame of the virtual messages when there is no real IMU
    rate: 100.0  # Hz of the virtual messages' stamp grid
    start_stamp: null  # s, first virtual stamp; null: the log's first
    gravity: 9.8  # m/s², acceleration the virtual messages report on +z
    gap_s: 0.1  # s, auto: real-IMU silences longer than this are filled
    zero_threshold: 1.0e-06  # auto: a reading with every component below this (m/s², rad/s) is dead
    max_stream_gap_s: 5.0  # s: no virtual messages inside a gap of the whole log this long
  topics: null  # topics to process; null: all topics read
  filters:  # point filters on each scan (sensor frame) before mapping
    filters: []  # filters run in order, e.g. [{type: range, min_range: 0.3}]; []: none
  filters_file: null  # YAML file whose filters: list is used instead, re-read when it changes; null: none

range:  # which laser returns are used
  min_range: 0.0  # m, returns closer than this are dropped
  max_range: 30.0  # m, returns at or beyond this count as no return (free space)
  missing_data_ray_length: 5.0  # m, length of the free-space ray of a beam with no return

local_slam:  # matching each scan against the active submap (Cartographer's local trajectory builder)
  voxel_filter_size: 0.025  # m, edge of the voxel filter applied to each scan before matching
  adaptive_voxel_filter:  # the coarsest voxel filter that keeps enough points for matching
    max_length: 0.5  # m, largest voxel edge tried
    min_num_points: 200  # points to keep at least (a scan with fewer keeps them all)
    max_range: 50.0  # m, points farther from the sensor are dropped
  use_online_correlative_scan_matching: true  # run the real-time correlative matcher before least squares
  real_time_correlative:  # exhaustive search around the predicted pose
    linear_search_window: 0.1  # m, ± search in x and y
    angular_search_window: 0.3490658503988659  # rad (20°), ± search in heading
    translation_delta_cost_weight: 0.1  # 1/m, score penalty on distance from the prediction
    rotation_delta_cost_weight: 0.1  # 1/rad, score penalty on heading change from the prediction
  least_squares:  # refinement of the pose on the submap's probability grid (Ceres scan matcher)
    occupied_space_weight: 1.0  # weight of the (1 − probability) residuals of the scan points
    translation_weight: 10.0  # weight of the pull toward the predicted position (residual in m)
    rotation_weight: 40.0  # weight of the pull toward the correlative heading, or the predicted one with the correlative off (residual in rad)
    max_iterations: 20  # least-squares iterations at most
    function_tolerance: 1.0e-06  # stop when the cost falls by less than this fraction
    parameter_tolerance: 1.0e-08  # stop when the step is below this (m / rad)
  motion_filter:  # a scan that moved too little since the last inserted one is not inserted (no node)
    max_time_seconds: 5.0  # s since the last inserted scan after which a scan is inserted anyway
    max_distance_meters: 0.2  # m moved since the last inserted scan above which a scan is inserted
    max_angle_radians: 0.017453292519943295  # rad (1°) turned since the last inserted scan above which a scan is inserted
  submaps:  # the submaps scans are inserted into
    num_range_data: 90  # scans per submap: a new one starts after this many, the older is finished at twice that
    resolution: 0.05  # m, cell size of the submap grids
    initial_num_cells: 100  # cells per side of a new submap grid (it grows as needed)
    range_data_inserter:  # how a scan updates the grid's probabilities
      hit_probability: 0.55  # probability a hit update stands for (> 0.5)
      miss_probability: 0.49  # probability a miss (free cell on a ray) stands for (< 0.5)
      insert_free_space: true  # clear the cells along the rays (false: hits only)
      missing_data_ray_length: 5.0  # m; unused by mapping (range.missing_data_ray_length sets the rays)
  odometry_calibration:  # odometry's scale and heading drift learnt from the matched motion, taken out of the prediction and the graph's odometry edges
    enabled: false  # correct the odometry by the estimate (the sparse_scans profile turns it on)
    memory_m: 50.0  # m of travel over which older motion fades out of the estimate (1/e)
    min_distance_m: 10.0  # m of odometry compared with matching before the estimate is applied
    prior_m: 5.0  # strength of the pull toward no error, as metres of travel that showed none
    max_scale_error: 0.1  # largest |scale - 1| of distances and turns the estimate may reach
    max_drift_per_m: 0.05235987755982989  # rad (3°) per metre, largest heading drift the estimate may reach
    outlier_fraction: 0.3  # an increment is left out when matching and odometry differ by more than this fraction of it (+ 0.05 m / 2°)
  odometry_doubt_distance: 0.05  # m apart odometry and pose-only predictions must be to search around both
  odometry_doubt_score_margin: 0.05  # score (probability) by which the pose-only match must beat the odometry one
  rotation_doubt_angle: 0.08726646259971647  # rad (5°) off the odometry heading beyond which a match is checked by a narrow search
  rotation_doubt_score_margin: 0.05  # score (probability) by which the wide match must beat the narrow one
  turn_score_margin: null  # score (probability) by which the correlative's best heading must beat the best match at the predicted heading to be taken; null: always taken (Cartographer)
  heading_prior_below: null  # rad: while odometry's heading noise σ for the step (measured by odometry_calibration) is at most this, weigh the correlative score by exp(-Δθ²/2σ²) instead of rotation_delta_cost_weight; null: never
  wide_search_below_score: null  # correlative score below which the scan is searched again in a window grown by the predicted step; null: never
  wide_search_per_meter: 2.0  # m of extra ± window per m of predicted step (odometry reporting a reversal as forward is off by twice the step)
  wide_search_max_window: 1.0  # m, largest ± window of that search (its headings stay within rotation_doubt_angle)
  wide_search_score_margin: 0.05  # score (probability) by which that wide match must beat the first
  prior_check_weights: [1.0, 1.0]  # [translation, rotation] weights of a second, weak-prior match; null: none
  prior_check_margin: 0.5  # fraction: the weak-prior match is taken when its misfit is lower by this much
  gap_seconds: 10.0  # s after the last scan from which a scan may come after a gap in the log
  gap_travel: 5.0  # m the prediction must have moved meanwhile (without odometry: the robot's mean speed over the silence)
  without_odometry:  # matching of scans that no odometry covers (laser-only logs, odometry gaps)
    enabled: true  # use these settings for such scans (false: they are matched like the others)
    prediction_damping: 1.0  # fraction (0-1) of the last matched motion repeated as the prediction (1: constant velocity)
    linear_search_window: 0.3  # m, ± correlative search in x and y
    angular_search_window: 0.5235987755982988  # rad (30°), ± correlative search in heading
    translation_delta_cost_weight: 0.1  # 1/m, correlative score penalty on distance from the prediction
    translation_weight: 1.0  # least-squares weight of the pull toward the predicted position
    rotation_weight: 1.0  # least-squares weight of the pull toward the correlative heading
    skip_last_score_margin: 0.05  # score by which a match predicted from the pose before the last must win; null: no such search
    skip_last_below_score: 1.0  # score (probability) below which that rival search runs
    late_scans: false  # blind matches far behind the last pose are taken as scans delivered late
    late_scan_backtrack: 0.07  # m behind the last pose (along its last step) a blind match must land to be taken as late
    late_scan_min_step: 0.02  # m, shortest last step for which a backtrack counts
  num_accumulated_range_data: 1  # consecutive scans merged into one before matching (1: none)
  use_imu_gravity_alignment: true  # logs with an IMU: level each scan by the IMU's tilt before matching
  imu_gravity_time_constant: 10.0  # s, time constant of the tilt correction toward the accelerometer
  imu_gravity_motion_compensation: true  # take the matched motion's acceleration (turns, speeding up, braking) out of the accelerometer first
  imu_gravity_accel_tolerance: 0.2  # m/s², the accelerometer corrects the tilt only while ||a| - g| is below this
  imu_gravity_max_yaw_rate: 0.2  # rad/s, IMU samples the matched motion does not cover correct the tilt only below this
  imu_gravity_motion_wait: 1.0  # s an IMU sample waits for the matched motion before it is taken without it
  imu_gravity_motion_window: 0.25  # s at least between the matched poses differenced for that motion (longer: less match noise)

pose_graph:  # global SLAM: nodes and submaps in one pose graph, loop closure, sparse pose adjustment
  optimize_every_n_nodes: 90  # nodes between optimizations (0: only at the end)
  optimize_every_fraction: 0.05  # fraction of the graph's nodes between optimizations once that is more (flat cost on long runs; 0: fixed interval)
  local_solve_above_nodes: 20000  # past this many nodes a periodic solve moves only the last two intervals' nodes and their submaps, the rest held (a huge graph's solve costs more than in proportion); the final solve covers all; 0: always all
  max_submaps_per_node: 3  # nearest finished submaps a new node is searched against
  max_old_nodes_per_submap: 60  # nodes (evenly spread) searched against a newly finished submap
  loop_closure_min_agreeing: 3  # matches that must agree on the correction to be accepted (1: every match)
  loop_closure_agreement_translation: 0.3  # m, how close agreeing corrections are in position
  loop_closure_agreement_rotation: 0.05235987755982989  # rad (3°), how close agreeing corrections are in heading
  loop_closure_sure_score: 0.8  # score (probability) from which a match is accepted alone
  constraint_builder:  # loop-closure search: branch and bound, then least squares
    sampling_ratio: 0.3  # fraction (0-1) of a new node's searches per submap that are run
    max_constraint_distance: 15.0  # m, node–submap distance beyond which no search is made
    min_score: 0.55  # score (probability) a match needs to become a constraint
    loop_closure_translation_weight: 11000.0  # √information (1/m) of loop closures in position
    loop_closure_rotation_weight: 100000.0  # √information (1/rad) of loop closures in heading
    fast_correlative:  # branch-and-bound matcher (Cartographer's fast correlative matcher)
      linear_search_window: 7.0  # m, ± largest search in x and y
      angular_search_window: 0.5235987755982988  # rad (30°), ± largest search in heading
      branch_and_bound_depth: 7  # levels of the search tree (precomputed max-grids)
      angle_block_lag: 0  # tree levels: depth h groups 2^max(0, h − lag) angles; null: every angle apart
      angular_step_range_quantile: 1.0  # quantile of the point ranges setting the angular step (1: the farthest point)
      min_score: 0.55  # score (probability) used only when the caller passes none (loop closure passes min_score)
      global_min_score: 0.6  # score a whole-submap search needs
      global_angular_search_window: 3.141592653589793  # rad (180°), ± whole-submap heading
    least_squares:  # refinement of each match on the submap grid
      occupied_space_weight: 20.0  # weight of the (1 − probability) residuals of the scan points
      translation_weight: 10.0  # weight of the pull toward the predicted position (residual in m)
      rotation_weight: 1.0  # weight of the pull toward the correlative heading (residual in rad)
      max_iterations: 10  # least-squares iterations at most
      function_tolerance: 1.0e-06  # stop when the cost falls by less than this fraction
      parameter_tolerance: 1.0e-08  # stop when the step is below this (m / rad)
  search_window:  # loop-closure window grown with graph distance d: min + per_meter·d, capped
    adaptive: true  # size windows by graph distance (false: always the largest)
    min_linear: 1.0  # m, ± linear window at distance 0
    linear_per_meter: 0.1  # m of linear window per m of graph distance
    min_angular: 0.17453292519943295  # rad (10°), ± angular window at distance 0
    angular_per_meter: 0.008726646259971648  # rad (0.5°) of angular window per m of graph distance
  matcher_translation_weight: 500.0  # √information (1/m) of a node in the submaps it went into, position
  matcher_rotation_weight: 1600.0  # √information (1/rad) of a node in the submaps it went into, heading
  local_slam_pose_translation_weight: 100000.0  # √information (1/m) of the local-SLAM motion between nodes
  local_slam_pose_rotation_weight: 100000.0  # √information (1/rad) of the local-SLAM turn between nodes
  odometry_translation_weight: 100000.0  # √information (1/m) of the odometry motion between nodes
  odometry_rotation_weight: 1000.0  # √information (1/rad) of the odometry turn between nodes
  odometry_gate_translation: 0.1  # m: odometry motion off local SLAM's by more is left out
  odometry_gate_rotation: 0.08726646259971647  # rad (5°): odometry turn off local SLAM's by more is left out
  gap_translation_noise: 0.1  # m per metre predicted: 1σ of the edge across a gap in the log (nodes on its two sides)
  gap_rotation_noise: 0.02  # rad per metre predicted: the same for the turn across a gap, when odometry's heading drift was not measured
  gap_min_rotation_noise: 0.005  # rad per metre: the least for it when measured (odometry's measured drift, the calibration's)
  gap_search_nodes: 30  # nodes after a gap searched against the finished submaps in a radius and window widened by 3x the gap's error
  huber_scale: 10.0  # Huber loss scale of loop-closure constraints (in √information-weighted residual units)
  loop_closure_filter:  # adaptive voxel filter thinning each node's points for loop closure
    max_length: 0.9  # m, largest voxel edge tried
    min_num_points: 100  # points to keep at least (a scan with fewer keeps them all)
    max_range: 50.0  # m, points farther from the sensor are dropped
  solver:  # Levenberg–Marquardt of the periodic optimizations
    max_iterations: 4  # Levenberg–Marquardt iterations at most
    function_tolerance: 1.0e-07  # relative cost decrease that ends the solve
    initial_lambda: 0.0001  # initial Levenberg–Marquardt damping
    max_lambda: 100000000.0  # damping beyond which no descent step is sought (the solve ends)
  final_solver:  # Levenberg–Marquardt of the final optimization
    max_iterations: 200  # Levenberg–Marquardt iterations at most
    function_tolerance: 1.0e-07  # relative cost decrease that ends the solve
    initial_lambda: 0.0001  # initial Levenberg–Marquardt damping
    max_lambda: 100000000.0  # damping beyond which no descent step is sought (the solve ends)
  background_optimization: false  # run periodic optimizations in a worker thread
  background_apply_after_nodes: 30  # nodes after which a background result is applied (0: at once)

refinement:  # final refinement: every scan matched against the whole optimized map, then smoothed
  enabled: true  # refine the trajectory after the final optimization
  iterations: 3  # rounds of render map → match every scan → solve
  resolution: 0.05  # m, cell size of the hits-only map the scans are matched against
  hit_probability: 0.55  # probability a hit update stands for in that map (> 0.5)
  occupied_space_weight: 20.0  # weight of the (1 − probability) residuals of the scan points
  translation_weight: 1.0  # weight of the pull toward the scan's pose before matching (residual in m)
  rotation_weight: 1.0  # weight of the pull toward the scan's heading before matching (residual in rad)
  max_iterations: 20  # least-squares iterations per scan match
  chain_translation_weight: 300.0  # √information (1/m) of the consecutive-scan motion
  chain_rotation_weight: 300.0  # √information (1/rad) of the consecutive-scan turn
  min_points: 10  # returns a scan needs for a map term (fewer: it follows its neighbours)
  solver:  # Levenberg–Marquardt of the refinement problem
    max_iterations: 50  # Levenberg–Marquardt iterations at most
    function_tolerance: 1.0e-07  # relative cost decrease that ends the solve
    initial_lambda: 0.0001  # initial Levenberg–Marquardt damping
    max_lambda: 100000000.0  # damping beyond which no descent step is sought (the solve ends)

output:  # what the job writes besides the trajectories
  resolution: 0.05  # m, cell size of the written occupancy map (map.pgm + map.yaml)
  write_png: true  # also write map.png (for viewing)
  map_overlays: true  # map.png with the trajectory, axes (m) and a scale bar; false: bare grid
  write_mcap: true  # also write run.mcap (/map, /scan, /tf, /tf_static, /trajectory; Foxglove)
