"""Odometry and fusion: wheel kinematics, IMU, EKF/UKF, the pose extrapolator SLAM uses."""
