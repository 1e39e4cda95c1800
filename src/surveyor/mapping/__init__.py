"""2D SLAM: probability grids, range insertion, submaps, scan matching, pose graph."""
