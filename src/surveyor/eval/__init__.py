"""Evaluation: the Kümmerle relation metric, ATE/RPE with Umeyama alignment, map metrics.

Relation errors, ATE, RPE, Umeyama alignment, timestamp association, comparison with a GPS track.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "Alignment": "alignment",
    "align_transform": "alignment",
    "apply_alignment": "alignment",
    "umeyama": "alignment",
    "associate": "association",
    "AteResult": "ate",
    "ate": "ate",
    "GpsComparison": "gps_comparison",
    "compare_estimates": "gps_comparison",
    "compare_to_gps": "gps_comparison",
    "read_gps_track": "gps_comparison",
    "RelationErrors": "relation_metric",
    "relation_errors": "relation_metric",
    "DeltaUnit": "rpe",
    "RpeResult": "rpe",
    "rpe": "rpe",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
