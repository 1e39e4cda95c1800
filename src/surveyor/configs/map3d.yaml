# surveyor: default configuration of the 3D mapping job (`surveyor map3d`): LiDAR odometry, ground removal, occupancy octree.
# Every option is listed with its default value; a config file passed to the job needs only the keys it changes.
# `--set key.path=value` overrides any key on the command line, e.g. `--set octree.resolution=0.2`.
# `surveyor config show --job map3d` prints the effective values.

input:  # which topics of the log are mapped
  cloud_topic: null  # PointCloud2 topic to map; None: the log's first PointCloud2 topic.
  imu_topic: null  # Imu topic for the rotation prior; None: the log's first Imu topic.
  use_imu: true  # Use the IMU's gyro as the rotation between scans when the log has one (without it the odometry predicts with constant velocity).

odometry:  # LiDAR odometry (scan to local map, KISS-ICP recipe); its sizes derive from max_range
  max_range: 100.0  # Points farther than this from the sensor (m) are dropped. It also sets the scale of the map: the voxel size and the map radius derive from it.
  min_range: 0.0  # Points nearer than this (m) are dropped: returns from the vehicle itself.
  deskew: true  # Correct each point for the motion during the sweep when per-point times are given (constant velocity over the sweep).
  voxel_size: null  # Voxel edge of the local map (m); None: max_range / 100, so a sensor that sees far gets a coarser map and keeps a similar point count.
  frame_voxel_factor: 0.5  # The frame added to the map is downsampled at this times voxel_size: finer than the map voxel so a voxel collects several real points.
  source_voxel_factor: 1.5  # The points registered are downsampled at this times voxel_size: coarser than the map, about one point per voxel, which keeps ICP cheap and its pairs apart.
  max_points_per_voxel: 20  # Most points a map voxel keeps; later points of a full voxel are dropped.
  map_radius: null  # Map voxels farther than this (m) from the sensor are removed; None: max_range, the farthest the next frame can see.
  max_iterations: 500  # Most ICP iterations per frame.
  convergence: 0.0001  # ICP stops when the norm of a pose increment (m and rad mixed) is below this.
  initial_threshold: 2.0  # Correspondence threshold σ (m) before any frame has moved enough to estimate it: generous, since the first motions are unknown.
  min_motion: 0.1  # A frame's deviation from the prediction (m, translation plus rotation reach at max_range) updates σ only when larger than this, as KISS-ICP: the many near-perfect predictions of smooth driving would otherwise shrink σ below the noise.
  fixed_threshold: null  # Use this σ (m) instead of the adaptive one (None: adaptive).
  correspondence_factor: 3.0  # Pairs farther apart than this times σ are not formed (3σ: the bulk of a Gaussian's mass).
  kernel_factor: 1.0  # Scale c of the Geman-McClure kernel as a fraction of σ (KISS-ICP: σ); smaller trusts only the closest pairs and makes each frame's pose noisier.
  recovery_inliers: 0.75  # When fewer than this fraction of the registered points find a pair, the prediction was likely far off (a sudden turn): ICP runs again from a threshold of initial_threshold, then refines at σ, and the result pairing more points is kept. 0 never retries (KISS-ICP's behaviour); on KITTI over 95 % pair up.

ground:  # ground points of every scan (seed 002: difference of normals)
  enabled: true  # Mark the ground points of every scan (cloud.ply's ground flag, the 2D projection of the rest).
  removal:  # the method and its options
    method: don  # don, grid (baseline) or patchwork (optional).
    sensor_height: null  # Sensor height above the ground (m); when set, it replaces the chosen method's own sensor_height (the one number a user usually knows).
    don:  # difference of normals (the default method)
      sensor_height: 1.73  # Height of the sensor above the ground it stands on (m); a first guess for levelling, which measures the actual height from the cloud.
      max_slope_deg: 15.0  # Steepest surface still ground (deg from level, after levelling): above the 8.5° of a 15 % drivable slope, far below a wall's 90°.
      max_don: 0.12  # Largest |n_small − n_large| / 2 on ground: sin(half the angle between the two normals); 0.12 allows 14° between the scales.
      beam_spacing_deg: 2.0  # Vertical angle between adjacent LiDAR beams (VLP-16: 2°); sets how far apart the rings are on a vertical surface at a given range.
      small_radius: 0.25  # Smallest small-scale radius (m).
      large_radius: 0.8  # Smallest large-scale radius (m).
      small_beams: 1.3  # Small-scale radius in beam spacings at the point's range: above 1, so that a vertical surface shows two rings at the small scale too.
      large_beams: 3.0  # Large-scale radius in beam spacings at the point's range.
      max_radius: 3.0  # Cap on both radii (m), for far points.
      voxel: 0.2  # Normals are computed on a voxel-grid sample of the cloud (centroids) of this size (m) and given to every point of the voxel: the rings are dense along azimuth, so this bounds the neighbours without losing the ring spacing.
      neighbours: 32  # Nearest voxels asked for per normal (the large radius cuts them).
      line_ratio: 0.02  # A neighbourhood whose second eigenvalue is below this fraction of the largest is a line (one ring): the most level normal is taken.
      max_step: 0.2  # A point this high (m) above the local ground, with a level large-scale normal, is ground: a curb face (≈ 0.15 m) is, a box face is not.
      max_height: 0.45  # A point higher (m) than this above the lowest point of the 3x3 cells around it is never ground (the flat top of a box); 0.15 m of step plus 15 % slope over the ~2 m that separate a point from that lowest point.
      column_radius: 0.15  # Overhang test: a point with another within this horizontal distance (m) and more than max_step above it is the foot of a wall, a pole or a box (the rings fire at one azimuth, so a vertical surface stacks its points), not ground; small, to keep the ground right in front of a wall (0: off).
      max_grade: 0.1  # Ground at horizontal range ρ is at most max_step + max_grade·ρ above the ground under the sensor (the mean grade between them): a lone ring on a far wall, above the horizon, is not ground.
      cell: 1.0  # Cell size (m) of the local-ground grid.
      level: true  # Level the cloud on the ground near the sensor first.
      workers: -1  # Threads of the KD-tree queries (-1: all cores).
    grid:  # polar-bin plane fits (the baseline method)
      sensor_height: 1.73  # Height of the sensor above the ground it stands on (m).
      zone_edges: [0.5, 4.0, 7.0, 10.0, 14.0, 20.0, 30.0, 45.0, 120.0]  # Zone boundaries (m, horizontal range, increasing); points nearer than the first are never ground. Widths grow like the ring spacing on the ground (range² · beam spacing / height).
      sectors: [16, 32, 48, 64, 72, 72, 72, 48]  # Azimuth sectors per zone (one fewer entry than zone_edges): bins of a few metres along azimuth.
      lowest: 10  # Lowest points whose mean starts the seeds.
      seed_height: 0.3  # Seeds lie at most this far (m) above the lowest points' mean.
      iterations: 3  # Plane refits on the points near the plane.
      max_distance: 0.2  # Ground points lie within this distance (m) of the bin's plane: above sensor noise and a 0.15 m curb, below a box or a wall.
      max_slope_deg: 15.0  # Steepest bin plane still ground (deg, levelled).
      max_step: 0.2  # Height allowance of the rise gate (m).
      max_grade: 0.1  # Ground at range ρ is at most max_step + max_grade·ρ above the ground under the sensor (mean grade between them).
      line_ratio: 0.02  # Second/largest eigenvalue below this: a line.
      column_radius: 0.15  # Overhang test: a point with another within this horizontal distance (m) and more than max_step above it is an obstacle's foot (0: off).
      level: true  # Level the cloud on the ground near the sensor first.
    patchwork:  # Patchwork++ through pypatchworkpp (for comparison)
      sensor_height: 1.73  # Sensor height above ground (m).
      min_range: 0.5  # Points nearer (m, horizontal) are left out by Patchwork++.
      max_range: 100.0  # Points farther (m) are left out.
      reflected_noise_removal: false  # Patchwork++'s RNR (needs real intensities; off for simulated ones).

octree:  # the occupancy octree (OctoMap's semantics and defaults)
  resolution: 0.1  # Edge of a finest cell (m); the tree covers 65536 cells per axis, so ±3276.8 m at 0.1 m. OctoMap has no default; 0.1 m is what its examples use.
  prob_hit: 0.7  # Probability that a cell holding a scan's endpoint is occupied: its log-odds is added to that cell once per scan (OctoMap's probHit).
  prob_miss: 0.4  # Probability that a cell a ray passes through is occupied: its log-odds (negative) is added to each cell crossed, once per scan (OctoMap's probMiss).
  clamping_min: 0.1192  # Lowest probability a cell keeps (OctoMap's clampingThresMin): a cell seen free many times can still turn occupied after a few hits, and equal clamped neighbours let the tree prune.
  clamping_max: 0.971  # Highest probability a cell keeps (OctoMap's clampingThresMax), so a moved obstacle is cleared after a few misses.
  occupancy_threshold: 0.5  # A cell whose probability is at or above this is occupied, below it free (OctoMap's occupancyThres); cells never observed are unknown.
  max_range: -1.0  # Longest ray inserted (m); -1 means no limit. A point farther away clears free space up to this range and marks no cell occupied (OctoMap's maxrange).

terrain:  # how scans become the terrain map
  insert_max_range: 40.0  # m: rays longer than this are inserted as free space up to this range only (their endpoint is not marked); ≤ 0: no limit. Far rays cost the most cells and are the least accurate.
  ground_guard_max: 3.0  # m: the longest stretch before a ground point its free-space ray leaves uncleared (the ray skims the ground there; see TerrainMapper._ray_ends); 0: clear every ray to its endpoint, as OctoMap.
  cloud_voxel: 0.05  # m: the accumulated cloud (cloud.ply) keeps one point per voxel.
  prune_every: 100  # Prune the octree (merge 8 equal children into one leaf, as OctoMap) every this many scans, so free space stays coarse in memory; 0: only before writing.
  max_pose_gap: 0.5  # s: with given poses, a scan between two poses further apart than this has no pose (skipped, counted) rather than a guessed one.

scan2d:  # the 2D projection of the non-ground points (scan2d.mcap)
  enabled: true  # Write scan2d.mcap: every scan's non-ground points as a LaserScan (/scan) in a level frame at the sensor, for the 2D stack (surveyor map DIR/scan2d.mcap).
  z_min: -1.5  # m below the sensor: lower end of the height band projected.
  z_max: 0.5  # m above the sensor: upper end of the height band projected.
  angle_increment_deg: 0.25  # Angle between the virtual scan's beams (deg).
  range_max: 40.0  # m: farther points are left out.
