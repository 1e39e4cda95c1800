# Profile odometry_led: local SLAM follows the odometry and refines it by least squares alone,
# for odometry better than a scan match over the step between scans (a sparse log with good
# odometry: a correlative search over a metre-long step turns the scan by a fraction of a degree
# at random, and the calibration learns that noise back as odometry error). Applied over the
# chosen profile when the trial of input.odometry_led_trial finds its map agreeing with itself
# at more revisits; `--profile sparse_scans+odometry_led` asks for it, `--set` overrides any key.
local_slam:
  use_online_correlative_scan_matching: false  # no search around the prediction: least squares from odometry's pose
  odometry_calibration:
    enabled: false  # odometry is taken as it is: there is no search error here to tell its own from
  least_squares:
    translation_weight: 100.0  # kept only where odometry is the better of the two over a step: least squares nudges the prediction, ten times Cartographer's pull
    rotation_weight: 400.0  # the same for the heading, now odometry's
  prior_check_weights: null  # no rival match with a weak prior: where odometry leads, a match on the scan alone is what it is trusted over
