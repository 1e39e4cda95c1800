"""Runners: one per job. Each opens its input, picks topics, decides the configuration from the
log's measured properties (and says so), feeds the messages through the algorithms and writes
the products. The only layer that ties reading, algorithms and writing together.

Runners ``map_log``, ``run_odometry``/``fuse_log``, ``preprocess_log``; input, products, profiles.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "LogSource": "log_source",
    "MappingResult": "map_job",
    "map_log": "map_job",
    "fuse_log": "odometry_job",
    "run_odometry": "odometry_job",
    "preprocess_log": "preprocess_job",
    "Products": "products",
    "ProfileChoice": "profiles",
    "choose_map_profile": "profiles",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
