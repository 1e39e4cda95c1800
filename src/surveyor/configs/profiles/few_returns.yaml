# Profile few_returns: most of a scan's rays return nothing (open spaces, a short-range scanner),
# so each match rests on a few walls and posts and turns with them. Chosen when the median share
# of a scan's beams with a return is under input.few_returns_threshold; `--profile none` maps
# without it, `--set` overrides any key here.
input:
  odometry_led_trial: true  # odometry over a step can be better than such a match, or worse: map both ways, keep the map that agrees with itself more
