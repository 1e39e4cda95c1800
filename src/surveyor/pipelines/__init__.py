"""Runners: one per job. Each opens its input, picks topics, decides the configuration from the
log's measured properties (and says so), feeds the messages through the algorithms and writes
the products. The only layer that ties reading, algorithms and writing together."""
