"""3D mapping: LiDAR odometry without an IMU, and the 3D maps built from its frames."""
