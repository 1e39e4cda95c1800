"""3D mapping: the OctoMap-compatible occupancy octree (issue 16)."""
