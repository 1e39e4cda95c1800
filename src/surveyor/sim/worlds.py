"""Built-in 2D worlds: wall segments plus a default waypoint route that revisits places.

A world is a set of line segments ``(x1, y1, x2, y2)`` in the map frame (walls, boxes,
pillars) and a route for the robot. Routes are closed (they end where they start), so driving
longer than one lap keeps revisiting the same places, which is what loop closure needs.

- ``office``: a 30 × 20 m floor, six rooms off a corridor, doors between rooms, furniture.
  Rich, asymmetric geometry, so scan matching has something to hold on to. Its route turns on
  the spot; an Ackermann robot drives its car route instead (through the corridor and the
  three lower rooms, no turn tighter than 2.2 m radius).
- ``corridor``: a 60 × 3 m corridor with bare walls: the degenerate case where scan matching
  cannot observe motion along the corridor axis.
- ``loop``: a 50 × 50 m yard around a 16 × 16 m block, with scattered posts; the route circles
  the block, so the end of a lap must be closed against its start.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError


@dataclass(slots=True)
class World:
    name: str
    segments: F64  # (M, 4) x1 y1 x2 y2
    route: F64  # (K, 2) waypoints; closed routes repeat the first point implicitly
    closed: bool = True
    laps: float = 1.0  # how much of the route a default run drives
    description: str = ""
    bounds: tuple[float, float, float, float] = field(default=(0.0, 0.0, 0.0, 0.0))
    # a route for robots with a turning radius (Ackermann), closed, and how much of it to drive
    car_route: F64 | None = None
    car_laps: float = 1.0

    def __post_init__(self) -> None:
        self.segments = np.ascontiguousarray(self.segments, dtype=np.float64).reshape(-1, 4)
        self.route = np.ascontiguousarray(self.route, dtype=np.float64).reshape(-1, 2)
        if self.car_route is not None:
            self.car_route = np.ascontiguousarray(self.car_route, dtype=np.float64).reshape(-1, 2)
        if len(self.route) < 2:
            raise ValueError(f"world {self.name!r}: a route needs at least two waypoints")
        if self.bounds == (0.0, 0.0, 0.0, 0.0):
            xs = np.concatenate([self.segments[:, 0], self.segments[:, 2]])
            ys = np.concatenate([self.segments[:, 1], self.segments[:, 3]])
            self.bounds = (float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max()))

    @property
    def start_pose(self) -> F64:
        """The first waypoint, facing the second one."""
        d = self.route[1] - self.route[0]
        return np.array([self.route[0, 0], self.route[0, 1], float(np.arctan2(d[1], d[0]))])

    def for_robot(self, kind: str) -> World:
        """The world as ``kind`` drives it: an Ackermann robot gets the car route, if any."""
        if kind != "ackermann" or self.car_route is None:
            return self
        return replace(self, route=self.car_route, closed=True, laps=self.car_laps, car_route=None)

    def starting_at(self, fraction: float) -> World:
        """The world with its route started ``fraction`` of the way round (a closed route's
        waypoints rolled to the nearest one; an open route is driven backwards from its end
        for fraction ≥ 0.5): where another robot in the same world starts."""
        k = len(self.route)
        if self.closed:
            i = round(fraction * k) % k
            return replace(self, route=np.roll(self.route, -i, axis=0))
        return replace(self, route=self.route[::-1].copy()) if fraction >= 0.5 else self

    def route_length(self) -> float:
        pts = np.vstack([self.route, self.route[:1]]) if self.closed else self.route
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


# --- geometry helpers -------------------------------------------------------------------------


def box(cx: float, cy: float, w: float, h: float, yaw: float = 0.0) -> list[list[float]]:
    """The four sides of a ``w × h`` rectangle centred at ``(cx, cy)``, rotated by ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    corners = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    pts = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in corners]
    return [[*pts[i], *pts[(i + 1) % 4]] for i in range(4)]


def wall(
    a: tuple[float, float], b: tuple[float, float], doors: Sequence[tuple[float, float]] = ()
) -> list[list[float]]:
    """A straight wall from ``a`` to ``b`` with door gaps ``(distance from a, width)``."""
    a_ = np.asarray(a, dtype=float)
    b_ = np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b_ - a_))
    u = (b_ - a_) / length
    cuts = [0.0]
    for centre, width in sorted(doors):
        cuts += [centre - width / 2, centre + width / 2]
    cuts.append(length)
    segs = []
    for s0, s1 in zip(cuts[0::2], cuts[1::2], strict=True):
        if s1 - s0 > 1e-9:
            segs.append([*(a_ + s0 * u), *(a_ + s1 * u)])
    return segs


def polygon(points: Sequence[tuple[float, float]]) -> list[list[float]]:
    return [[*points[i], *points[(i + 1) % len(points)]] for i in range(len(points))]


def rounded_rectangle(
    x0: float, y0: float, x1: float, y1: float, r: float, per_corner: int = 6
) -> list[tuple[float, float]]:
    """Counter-clockwise waypoints starting at the middle of the bottom side."""
    pts: list[tuple[float, float]] = [((x0 + x1) / 2, y0)]
    centres = [(x1 - r, y0 + r, -np.pi / 2), (x1 - r, y1 - r, 0.0)]
    centres += [(x0 + r, y1 - r, np.pi / 2), (x0 + r, y0 + r, np.pi)]
    for cx, cy, a0 in centres:
        for a in np.linspace(a0, a0 + np.pi / 2, per_corner):
            pts.append((float(cx + r * np.cos(a)), float(cy + r * np.sin(a))))
    return pts


def filleted(corners: Sequence[tuple[float, float]], radius: float, step: float = 0.2) -> F64:
    """A closed route through ``corners`` with each corner rounded to a ``radius`` arc.

    Radii shrink where two corners are too close for both arcs. Collinear corners stay points
    (start a route on a straight leg that way)."""
    p = np.asarray(corners, dtype=np.float64)
    n = len(p)
    out: list[F64] = []
    for i in range(n):
        a, c, b = p[i - 1], p[i], p[(i + 1) % n]
        u1 = (c - a) / np.linalg.norm(c - a)
        u2 = (b - c) / np.linalg.norm(b - c)
        turn = float(np.arctan2(u1[0] * u2[1] - u1[1] * u2[0], u1 @ u2))
        if abs(turn) < 1e-6:
            out.append(c[None])
            continue
        half_leg = 0.5 * min(np.linalg.norm(c - a), np.linalg.norm(b - c))
        r = min(radius, half_leg / np.tan(abs(turn) / 2))
        t1 = c - u1 * r * np.tan(abs(turn) / 2)
        left = np.array([-u1[1], u1[0]]) * np.sign(turn)
        centre = t1 + left * r
        a0 = np.arctan2(t1[1] - centre[1], t1[0] - centre[0])
        k = max(2, int(np.ceil(abs(turn) * r / step)) + 1)
        ang = a0 + np.linspace(0.0, turn, k)
        out.append(centre + r * np.column_stack([np.cos(ang), np.sin(ang)]))
    return np.vstack(out)


# --- the worlds -------------------------------------------------------------------------------

DOOR = 1.8


def _office() -> World:
    s: list[list[float]] = []
    s += polygon([(0, 0), (30, 0), (30, 20), (0, 20)])
    # corridor y in [9, 11]; doors into the rooms below (B1..B3) and above (A1..A3)
    s += wall((0, 9), (30, 9), doors=[(4.0, DOOR), (15.5, DOOR), (25.0, 2.4)])
    s += wall((0, 11), (30, 11), doors=[(6.0, DOOR), (16.5, DOOR), (26.0, DOOR)])
    # room dividers, with doors between neighbouring rooms
    s += wall((10, 0), (10, 9), doors=[(4.5, DOOR)])
    s += wall((21, 0), (21, 9), doors=[(3.0, DOOR)])
    s += wall((12, 11), (12, 20), doors=[(5.0, DOOR)])
    s += wall((21, 11), (21, 20))
    # corridor: wall columns sticking out, unevenly spaced so places along it differ
    for cx, cy in [(8.2, 9.15), (13.0, 10.85), (20.0, 9.15), (22.7, 10.85), (28.0, 9.15)]:
        s += box(cx, cy, 0.5, 0.3)
    # B1: table, cabinet, pillar
    s += box(5.0, 2.2, 2.4, 1.2)
    s += box(0.5, 6.5, 0.6, 1.8)
    s += box(8.3, 7.6, 0.4, 0.4)
    # B2: two desks and a column
    s += box(13.0, 1.6, 1.6, 0.8)
    s += box(18.0, 1.8, 1.6, 0.8, yaw=0.3)
    s += box(19.5, 7.0, 0.5, 0.5)
    # B3: an island to drive around, a shelf
    s += box(26.0, 5.0, 1.4, 1.4)
    s += box(29.5, 1.5, 0.8, 2.0)
    # A1: a meeting table to drive around, a sideboard
    s += box(6.0, 15.5, 3.0, 1.5)
    s += box(1.0, 19.3, 1.6, 0.6)
    # A2: shelves and a crate
    s += box(18.5, 19.3, 3.0, 0.6)
    s += box(14.2, 13.2, 1.0, 1.0, yaw=0.5)
    # A3: boxes
    s += box(28.8, 14.0, 1.0, 2.0)
    s += box(24.0, 19.0, 2.0, 0.8)
    route = [
        (4.0, 10.0),
        (4.0, 7.5),
        (6.5, 4.5),
        (10.0, 4.5),
        (13.0, 4.5),
        (15.5, 6.5),
        (15.5, 10.0),
        (24.4, 10.0),
        (24.4, 7.8),
        (23.8, 5.0),
        (26.0, 2.8),
        (28.2, 5.0),
        (25.6, 7.8),
        (25.6, 10.0),
        (16.5, 10.0),
        (16.5, 13.0),
        (15.0, 16.0),
        (12.0, 16.0),
        (9.5, 17.8),
        (6.0, 18.0),
        (2.5, 15.5),
        (4.5, 13.0),
        (6.0, 12.5),
        (6.0, 10.0),
    ]
    # clockwise: corridor east, down through B3's wide door, west through B3, B2 and B1 (the
    # doors in the dividers), up through B1's door into the corridor again
    car = [(10.0, 10.1), (24.7, 10.1), (24.7, 3.0), (19.5, 3.0), (14.0, 4.5), (4.0, 4.5)]
    car += [(4.0, 10.1)]
    return World(
        "office",
        np.array(s),
        np.array(route),
        closed=True,
        laps=1.4,
        description="30 x 20 m office: rooms, doors, corridor, furniture",
        car_route=filleted(car, radius=2.2),
        car_laps=2.0,
    )


def _corridor() -> World:
    s = polygon([(0, -1.5), (60, -1.5), (60, 1.5), (0, 1.5)])
    route = [(3.0, -0.6), (56.0, -0.6), (57.2, 0.0), (56.0, 0.6), (3.0, 0.6), (1.8, 0.0)]
    return World(
        "corridor",
        np.array(s),
        np.array(route),
        closed=True,
        laps=1.0,
        description="60 x 3 m featureless corridor (degenerate for scan matching)",
    )


def _loop() -> World:
    s: list[list[float]] = []
    s += polygon([(-25, -25), (25, -25), (25, 25), (-25, 25)])
    # the block: a building with an entrance recess and a bay, so its sides differ
    s += polygon(
        [
            (-8, -8),
            (-1, -8),
            (-1, -6.5),
            (1.5, -6.5),
            (1.5, -8),
            (8, -8),
            (8, 3),
            (9.5, 3),
            (9.5, 6),
            (8, 6),
            (8, 8),
            (-8, 8),
        ]
    )
    # posts and crates in the yard, placed irregularly
    posts = [(-12, -19), (5, -20), (19, -12), (20.5, 4), (12, 19), (-4, 20), (-19.5, 10)]
    posts += [(-20, -6), (-11.5, 11.5), (11.5, -11.5), (0, 12), (-12, 0)]
    for px, py in posts:
        s += box(px, py, 0.5, 0.5)
    s += box(17.0, 22.5, 4.0, 1.5)
    s += box(-22.0, -18.0, 2.0, 3.0)
    s += box(22.0, -21.0, 1.5, 1.5, yaw=0.4)
    route = rounded_rectangle(-15.5, -15.5, 15.5, 15.5, r=4.0)
    return World(
        "loop",
        np.array(s),
        np.array(route),
        closed=True,
        laps=1.25,
        description="50 x 50 m yard around a block; the route closes a 117 m loop",
    )


_WORLDS: dict[str, Callable[[], World]] = {
    "office": _office,
    "corridor": _corridor,
    "loop": _loop,
}


def list_worlds() -> list[str]:
    return list(_WORLDS)


def get_world(name: str) -> World:
    try:
        return _WORLDS[name]()
    except KeyError:
        raise ConfigError(f"unknown world {name!r}; known: {', '.join(_WORLDS)}") from None
