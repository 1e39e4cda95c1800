"""A tf-like buffer: static and time-stamped dynamic transforms, looked up with interpolation."""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se3
from surveyor.core.errors import TransformError
from surveyor.core.messages import TransformStamped


def _strip(frame: str) -> str:
    # ROS 1 logs often carry a leading slash ("/base_link"); tf2 dropped it.
    return frame.lstrip("/")


@dataclass
class _Edge:
    static: bool
    stamps: list[float] = field(default_factory=list)
    mats: list[np.ndarray] = field(default_factory=list)

    def at(self, t: float | None, tolerance: float) -> np.ndarray:
        if self.static or len(self.stamps) == 1:
            return self.mats[-1]
        if t is None:
            return self.mats[-1]
        i = bisect.bisect_right(self.stamps, t)
        if i == 0:
            if self.stamps[0] - t <= tolerance:
                return self.mats[0]
            raise TransformError(
                f"time {t:.6f} is before the first transform ({self.stamps[0]:.6f})"
            )
        if i == len(self.stamps):
            if t - self.stamps[-1] <= tolerance:
                return self.mats[-1]
            raise TransformError(
                f"time {t:.6f} is after the last transform ({self.stamps[-1]:.6f})"
            )
        t0, t1 = self.stamps[i - 1], self.stamps[i]
        alpha = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        return se3.interpolate(self.mats[i - 1], self.mats[i], alpha)


class TransformTree:
    """Answers ``lookup(target, source, t)``: the pose of ``source`` in ``target`` at time t.

    Every child has one parent (as in tf). Dynamic edges are interpolated between the two
    neighbouring stamps; ``extrapolation`` seconds past either end are answered with the end value.
    """

    def __init__(self, extrapolation: float = 0.1, max_history: int | None = None) -> None:
        self._parent: dict[str, str] = {}
        self._edges: dict[str, _Edge] = {}
        self.extrapolation = extrapolation
        self.max_history = max_history

    def add(self, tf: TransformStamped) -> None:
        parent, child = _strip(tf.parent), _strip(tf.child)
        if parent == child:
            raise TransformError(f"transform from {parent!r} to itself")
        m = se3.from_translation_quat(tf.translation, tf.rotation)
        edge = self._edges.get(child)
        if edge is None or self._parent.get(child) != parent:
            edge = _Edge(static=tf.static)
            self._edges[child] = edge
            self._parent[child] = parent
        if edge.static or tf.static:
            edge.static = True
            edge.stamps, edge.mats = [tf.stamp], [m]
            return
        if edge.stamps and tf.stamp < edge.stamps[-1]:
            i = bisect.bisect_right(edge.stamps, tf.stamp)
            edge.stamps.insert(i, tf.stamp)
            edge.mats.insert(i, m)
        else:
            edge.stamps.append(tf.stamp)
            edge.mats.append(m)
        if self.max_history is not None and len(edge.stamps) > self.max_history:
            drop = len(edge.stamps) - self.max_history
            del edge.stamps[:drop]
            del edge.mats[:drop]

    @property
    def frames(self) -> set[str]:
        return set(self._parent) | set(self._parent.values())

    def has(self, frame: str) -> bool:
        return _strip(frame) in self.frames

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        seen = {frame}
        while chain[-1] in self._parent:
            p = self._parent[chain[-1]]
            if p in seen:
                raise TransformError(f"transform loop through {p!r}")
            seen.add(p)
            chain.append(p)
        return chain

    def _to_ancestor(self, chain: list[str], ancestor: str, t: float | None) -> np.ndarray:
        m = np.eye(4)
        for child in chain:
            if child == ancestor:
                break
            m = self._edges[child].at(t, self.extrapolation) @ m
        return m

    def lookup(self, target: str, source: str, t: float | None = None) -> np.ndarray:
        """4x4 matrix mapping points in ``source`` coordinates to ``target`` coordinates."""
        target, source = _strip(target), _strip(source)
        if target == source:
            return np.eye(4)
        for f in (target, source):
            if f not in self.frames:
                raise TransformError(f"unknown frame {f!r}")
        ct, cs = self._chain(target), self._chain(source)
        common = next((f for f in cs if f in set(ct)), None)
        if common is None:
            raise TransformError(f"no path between {target!r} and {source!r}")
        source_in_common = self._to_ancestor(cs, common, t)
        target_in_common = self._to_ancestor(ct, common, t)
        return se3.inverse(target_in_common) @ source_in_common

    def lookup_2d(self, target: str, source: str, t: float | None = None) -> np.ndarray:
        return se3.se3_to_se2(self.lookup(target, source, t))
