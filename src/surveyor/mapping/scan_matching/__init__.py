"""Scan-to-grid matchers: real-time correlative, least squares, branch and bound.

Each matcher with its options and result, the branch-and-bound precomputation grids, batch matching.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "BatchMatch": "batch_matching",
    "match_batch": "batch_matching",
    "BranchAndBoundMatcher": "branch_and_bound",
    "BranchAndBoundOptions": "branch_and_bound",
    "BranchAndBoundResult": "branch_and_bound",
    "LeastSquaresMatcher": "least_squares",
    "LeastSquaresOptions": "least_squares",
    "LeastSquaresResult": "least_squares",
    "PrecomputationGrids": "precomputation_grids",
    "CorrelativeResult": "real_time_correlative",
    "RealTimeCorrelativeMatcher": "real_time_correlative",
    "RealTimeCorrelativeOptions": "real_time_correlative",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
