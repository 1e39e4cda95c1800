"""Readers and writers: every reader yields ``core`` messages in time order and counts skips."""
