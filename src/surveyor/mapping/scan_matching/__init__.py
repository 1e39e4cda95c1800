"""Scan-to-grid matchers: real-time correlative, least squares, branch and bound."""

from surveyor.mapping.scan_matching.branch_and_bound import (
    BranchAndBoundMatcher,
    BranchAndBoundOptions,
    BranchAndBoundResult,
)
from surveyor.mapping.scan_matching.least_squares import (
    LeastSquaresMatcher,
    LeastSquaresOptions,
    LeastSquaresResult,
)
from surveyor.mapping.scan_matching.precomputation_grids import PrecomputationGrids
from surveyor.mapping.scan_matching.real_time_correlative import (
    CorrelativeResult,
    RealTimeCorrelativeMatcher,
    RealTimeCorrelativeOptions,
)

__all__ = [
    "BranchAndBoundMatcher",
    "BranchAndBoundOptions",
    "BranchAndBoundResult",
    "CorrelativeResult",
    "LeastSquaresMatcher",
    "LeastSquaresOptions",
    "LeastSquaresResult",
    "PrecomputationGrids",
    "RealTimeCorrelativeMatcher",
    "RealTimeCorrelativeOptions",
]
