"""Global SLAM's pose graph: constraints, sparse pose adjustment.

The pose graph and its options, the loop-closure constraint builder, search windows, the SPA solver.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "ConstraintBuilder": "constraint_builder",
    "ConstraintBuilderOptions": "constraint_builder",
    "Constraint": "graph_elements",
    "Node": "graph_elements",
    "SubmapEntry": "graph_elements",
    "PoseGraph": "pose_graph_2d",
    "PoseGraphOptions": "pose_graph_options",
    "build_problem": "problem_builder",
    "GraphDistances": "search_distance",
    "SearchWindowOptions": "search_distance",
    "SolveSummary": "spa_solver",
    "SolverOptions": "spa_solver",
    "SpaProblem": "spa_solver",
    "solve": "spa_solver",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
