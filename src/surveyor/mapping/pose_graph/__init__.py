"""Global SLAM's pose graph: constraints, sparse pose adjustment."""
