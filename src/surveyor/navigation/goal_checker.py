"""Goal checking as Nav2's ``SimpleGoalChecker``: position within ``xy_tolerance`` and heading
within ``yaw_tolerance``.

Stateful by default: once the position is within tolerance it counts as reached until
:meth:`GoalChecker.reset` (or a new goal), and only the heading is checked afterwards. A robot
rotating in place on the goal drifts a little; without the latch, that drift could un-reach the
position while the heading is being corrected, and the robot would set off again.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field


class GoalCheckerOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    xy_tolerance: float = Field(0.25, gt=0, description="m from the goal's position")
    yaw_tolerance: float = Field(0.25, gt=0, description="rad from the goal's heading")
    stateful: bool = Field(True, description="once the position is reached, check yaw only")


class GoalChecker:
    def __init__(
        self,
        options: GoalCheckerOptions | None = None,
        *,
        xy_tolerance: float | None = None,
        yaw_tolerance: float | None = None,
        stateful: bool | None = None,
    ) -> None:
        o = (options or GoalCheckerOptions()).model_dump()
        for key, value in (
            ("xy_tolerance", xy_tolerance),
            ("yaw_tolerance", yaw_tolerance),
            ("stateful", stateful),
        ):
            if value is not None:
                o[key] = value
        self.options = GoalCheckerOptions(**o)
        self._xy_reached = False
        self._goal: tuple[float, float, float] | None = None

    def reset(self) -> None:
        """Forget that the position was reached (a new goal does this by itself)."""
        self._xy_reached = False

    @property
    def xy_reached(self) -> bool:
        return self._xy_reached

    def is_reached(self, pose: ArrayLike, goal: ArrayLike) -> bool:
        """Whether ``pose`` ``(3,)`` is at ``goal`` ``(3,)`` (or ``(2,)``: position only)."""
        p = np.asarray(pose, dtype=np.float64).reshape(-1)
        g = np.asarray(goal, dtype=np.float64).reshape(-1)
        key = (float(g[0]), float(g[1]), float(g[2]) if len(g) > 2 else float("nan"))
        if key != self._goal and not (self._goal is not None and _same(key, self._goal)):
            self._goal = key
            self._xy_reached = False
        o = self.options
        near = bool(np.hypot(p[0] - g[0], p[1] - g[1]) <= o.xy_tolerance)
        if o.stateful:
            self._xy_reached = self._xy_reached or near
            near = self._xy_reached
        if not near:
            return False
        if len(g) < 3:
            return True
        dyaw = (p[2] - g[2] + np.pi) % (2.0 * np.pi) - np.pi
        return bool(abs(dyaw) <= o.yaw_tolerance)


def _same(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    """Equal goals, a NaN (no heading) matching a NaN."""
    return all(x == y or (np.isnan(x) and np.isnan(y)) for x, y in zip(a, b, strict=True))
