"""Sensor preprocessing: pure functions on messages and arrays (filters, sync, frame fixes)."""
