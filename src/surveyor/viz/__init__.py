"""Figures: maps and trajectories, odometry comparisons (matplotlib, imported lazily)."""
