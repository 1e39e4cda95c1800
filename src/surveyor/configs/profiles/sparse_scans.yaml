# Profile sparse_scans: consecutive scans are far apart (a log that kept about one scan per metre
# or per tens of degrees, or a slow scan rate). Chosen when the median odometry motion between
# moving scans exceeds input.sparse_step_threshold or input.sparse_turn_threshold; `--profile none`
# maps without it, `--set` overrides any key here.
input:
  odometry_led_trial: true  # odometry over a metre can be better than a scan match over it, or much worse: map both ways, keep the map that agrees with itself more
local_slam:
  odometry_doubt_distance: .inf  # no pose-only rival: past matched motion says nothing of a metre-long step that odometry does not say better
  wide_search_below_score: 0.4  # odometry over a second or a metre can be wrong by more than the window: a poor match searches wider
  wide_search_score_margin: 0.15  # and must win clearly: sparse submaps score low, and corridors offer look-alike places a metre off
  odometry_calibration:
    enabled: true  # a metre of wheel travel per scan: odometry's scale and drift matter as much as its noise
  submaps:
    num_range_data: 20  # each scan stands for a metre or more of travel: 20 of them span what 90 dense ones do
    range_data_inserter:
      hit_probability: 0.75  # a wall cell is seen by a few scans, not tens: each hit must count for more
      miss_probability: 0.45  # the same for the free cells the rays cross
pose_graph:
  local_slam_pose_translation_weight: 10000.0  # an edge between nodes spans ten times the motion of a dense log's: a tenth of the weight
  local_slam_pose_rotation_weight: 10000.0  # the same for the turn between nodes
  odometry_translation_weight: 10000.0  # odometry over a metre or more drifts as much more
  odometry_rotation_weight: 100.0  # the same for the odometry turn
  constraint_builder:
    sampling_ratio: 1.0  # few nodes per metre: search every node against the submaps near it
