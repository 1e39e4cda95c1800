"""Geometry, time, message types, transform tree and config: imported by every layer."""
