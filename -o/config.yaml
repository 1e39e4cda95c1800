input:
  scan_topic: null
  odom_topic: null
  use_odometry: true
  tracking_frame: base_link
  echo: first
  odometry_wait_seconds: 1.0
  start: null
  end: null
  odometry_constraints: true
  burst_threshold: 0.1
  sparse_step_threshold: 0.2
  sparse_turn_threshold: 0.08726646259971647
  odometry_time_offset: auto
  odometry_lag:
    max_lag: 0.5
    step: 0.005
    min_turning: 3.0
    min_scans: 100
    window_scans: 1000
    every_scans: 250
    min_improvement: 0.1
    outlier: 0.05
  wheels: null
  fuse_imu: true
  fusion:
    input:
      odom_topic: null
      imu_topic: null
      gps_topic: null
      pose_topic: null
      wheel_source: auto
      reorder_window: 0.1
      wheel_timing: auto
      wheel_integrator: exact
    filter:
      kind: ekf
      estimate_accel: false
      estimate_gyro_bias: false
      max_step: 0.05
      ukf_alpha: 1.0
      ukf_beta: 2.0
      ukf_kappa: 0.0
    fuse:
      wheel_speed: true
      wheel_yaw_rate: auto
      imu_timeout: 0.5
      imu_yaw_rate: true
      imu_orientation: false
      zero_velocity: true
      gps: false
      pose: true
    process_noise:
      position: 0.1
      heading: 0.005
      velocity: 1.0
      yaw_rate: 1.0
      accel: 2.0
      gyro_bias: 0.0001
    initial_std:
      position: 0.01
      heading: 0.01
      velocity: 1.0
      yaw_rate: 1.0
      accel: 1.0
      gyro_bias: 0.01
    noise:
      wheel_speed: 0.05
      wheel_yaw_rate: 0.1
      imu_yaw_rate: 0.01
      imu_yaw: 0.05
      gps_position: 2.0
      pose_position: 0.1
      pose_heading: 0.05
      zero_yaw_rate: 0.002
      zero_speed_threshold: 0.01
      zero_yaw_rate_threshold: 0.02
    gate:
      enabled: true
      probability: 0.999
      kinds: null
      max_consecutive_rejections: 50
    imu:
      up_axis: auto
      gravity_samples: 30
      rest_bias: true
      rest_bias_min_samples: 10
      quiet_window: 0.5
      quiet_gyro_std: 0.01
      quiet_accel_std: 0.05
      quiet_max_wheel_yaw_rate: 0.02
    gps:
      origin: null
      min_status: 0
      max_horizontal_std: 10.0
      use_message_covariance: true
      init_distance: 5.0
      antenna_offset:
      - 0.0
      - 0.0
    compare:
      alignment: se2
      transform:
      - 0.0
      - 0.0
      - 0.0
      max_time_gap: 0.5
    wheels:
      wheel_radius: 0.1
      half_track: 0.25
      ticks_per_rev: 2048
      wheelbase: 1.0
      left_scale: 1.0
      right_scale: 1.0
      ticks_wrap: null
  split: 1
sensors:
  clock:
    method: auto
    reference_topic: null
    offsets: {}
    max_lag_s: 2.0
    same_clock_tolerance_s: 1.0
    motion_grid_s: 0.005
    motion_smoothing_s: 0.1
    min_correlation: 0.5
    min_yaw_rate_std: 0.05
    min_overlap_s: 10.0
    max_halves_disagreement_s: 0.02
    receive_zero_s: 1.0e-06
  dispatch:
    reorder_window_s: 0.5
    silent_timeout_s: 2.0
    max_jump_s: 60.0
  repair:
    frame_ids: {}
    default_frame_ids:
      Imu: imu_link
      LaserScan: laser
      PointCloud: lidar
      Odometry: odom
      NavSatFix: gps
      Twist: base_link
      WheelState: base_link
      PoseStamped: map
    zero_stamps: receive
    bad_ranges: nan
    navsat_covariance:
    - 4.0
    - 4.0
    - 16.0
    duplicates: drop
  virtual_imu:
    enabled: 'off'
    topic: null
    frame_id: imu_link
    rate: 100.0
    start_stamp: null
    gravity: 9.8
    gap_s: 0.1
    zero_threshold: 1.0e-06
    max_stream_gap_s: 5.0
  topics: null
  filters:
    filters: []
  filters_file: null
range:
  min_range: 0.0
  max_range: 30.0
  missing_data_ray_length: 5.0
local_slam:
  voxel_filter_size: 0.025
  adaptive_voxel_filter:
    max_length: 0.5
    min_num_points: 200
    max_range: 50.0
  use_online_correlative_scan_matching: true
  real_time_correlative:
    linear_search_window: 0.1
    angular_search_window: 0.3490658503988659
    translation_delta_cost_weight: 0.1
    rotation_delta_cost_weight: 0.1
  least_squares:
    occupied_space_weight: 1.0
    translation_weight: 10.0
    rotation_weight: 40.0
    max_iterations: 20
    function_tolerance: 1.0e-06
    parameter_tolerance: 1.0e-08
  motion_filter:
    max_time_seconds: 5.0
    max_distance_meters: 0.2
    max_angle_radians: 0.017453292519943295
  submaps:
    num_range_data: 90
    resolution: 0.05
    initial_num_cells: 100
    range_data_inserter:
      hit_probability: 0.55
      miss_probability: 0.49
      insert_free_space: true
      missing_data_ray_length: 5.0
  odometry_calibration:
    enabled: false
    memory_m: 50.0
    min_distance_m: 10.0
    prior_m: 5.0
    max_scale_error: 0.1
    max_drift_per_m: 0.05235987755982989
    outlier_fraction: 0.3
  odometry_doubt_distance: 0.05
  odometry_doubt_score_margin: 0.05
  rotation_doubt_angle: 0.08726646259971647
  rotation_doubt_score_margin: 0.05
  wide_search_below_score: null
  wide_search_per_meter: 2.0
  wide_search_max_window: 1.0
  wide_search_score_margin: 0.05
  prior_check_weights:
  - 1.0
  - 1.0
  prior_check_margin: 0.5
  gap_seconds: 10.0
  gap_travel: 5.0
  without_odometry:
    enabled: true
    prediction_damping: 0.5
    linear_search_window: 0.3
    angular_search_window: 0.5235987755982988
    translation_delta_cost_weight: 0.1
    translation_weight: 1.0
    rotation_weight: 1.0
    skip_last_score_margin: 0.05
    skip_last_below_score: 1.0
    late_scans: false
    late_scan_backtrack: 0.07
    late_scan_min_step: 0.02
  num_accumulated_range_data: 1
  use_imu_gravity_alignment: true
  imu_gravity_time_constant: 10.0
  imu_gravity_motion_compensation: true
  imu_gravity_accel_tolerance: 0.2
  imu_gravity_max_yaw_rate: 0.2
  imu_gravity_motion_wait: 1.0
  imu_gravity_motion_window: 0.25
pose_graph:
  optimize_every_n_nodes: 90
  optimize_every_fraction: 0.05
  max_submaps_per_node: 3
  max_old_nodes_per_submap: 60
  loop_closure_min_agreeing: 3
  loop_closure_agreement_translation: 0.3
  loop_closure_agreement_rotation: 0.05235987755982989
  loop_closure_sure_score: 0.8
  constraint_builder:
    sampling_ratio: 0.3
    max_constraint_distance: 15.0
    min_score: 0.55
    loop_closure_translation_weight: 11000.0
    loop_closure_rotation_weight: 100000.0
    fast_correlative:
      linear_search_window: 7.0
      angular_search_window: 0.5235987755982988
      branch_and_bound_depth: 7
      angle_block_lag: 0
      angular_step_range_quantile: 1.0
      min_score: 0.55
      global_min_score: 0.6
      global_angular_search_window: 3.141592653589793
    least_squares:
      occupied_space_weight: 20.0
      translation_weight: 10.0
      rotation_weight: 1.0
      max_iterations: 10
      function_tolerance: 1.0e-06
      parameter_tolerance: 1.0e-08
  search_window:
    adaptive: true
    min_linear: 1.0
    linear_per_meter: 0.1
    min_angular: 0.17453292519943295
    angular_per_meter: 0.008726646259971648
  matcher_translation_weight: 500.0
  matcher_rotation_weight: 1600.0
  local_slam_pose_translation_weight: 100000.0
  local_slam_pose_rotation_weight: 100000.0
  odometry_translation_weight: 100000.0
  odometry_rotation_weight: 1000.0
  odometry_gate_translation: 0.1
  odometry_gate_rotation: 0.08726646259971647
  gap_translation_noise: 0.1
  gap_rotation_noise: 0.02
  gap_min_rotation_noise: 0.005
  gap_search_nodes: 30
  huber_scale: 10.0
  loop_closure_filter:
    max_length: 0.9
    min_num_points: 100
    max_range: 50.0
  solver:
    max_iterations: 4
    function_tolerance: 1.0e-07
    initial_lambda: 0.0001
    max_lambda: 100000000.0
  final_solver:
    max_iterations: 200
    function_tolerance: 1.0e-07
    initial_lambda: 0.0001
    max_lambda: 100000000.0
  background_optimization: false
  background_apply_after_nodes: 30
refinement:
  enabled: true
  iterations: 3
  resolution: 0.05
  hit_probability: 0.55
  occupied_space_weight: 20.0
  translation_weight: 1.0
  rotation_weight: 1.0
  max_iterations: 20
  chain_translation_weight: 300.0
  chain_rotation_weight: 300.0
  min_points: 10
  solver:
    max_iterations: 50
    function_tolerance: 1.0e-07
    initial_lambda: 0.0001
    max_lambda: 100000000.0
output:
  resolution: 0.05
  write_png: true
  map_overlays: true
  write_mcap: true
