from __future__ import annotations

import numpy as np
import pytest

from surveyor.core import se3
from surveyor.core.errors import TransformError
from surveyor.core.messages import TransformStamped
from surveyor.core.transform_tree import TransformTree


def _tf(t: float, parent: str, child: str, x: float, y: float, yaw: float, static: bool = False):
    return TransformStamped(t, parent, child, np.array([x, y, 0.0]), se3.yaw_to_quat(yaw), static)


def test_static_and_dynamic_chain_with_interpolation() -> None:
    tree = TransformTree()
    tree.add(_tf(0.0, "base_link", "laser", 0.1, 0.0, 0.0, static=True))
    tree.add(_tf(0.0, "/odom", "/base_link", 0.0, 0.0, 0.0))
    tree.add(_tf(1.0, "odom", "base_link", 2.0, 0.0, np.pi / 2))
    m = tree.lookup("odom", "laser", 0.5)
    # Halfway: base at (1, 0) facing 45°, laser 0.1 m ahead of it.
    expect = np.array([1.0 + 0.1 * np.cos(np.pi / 4), 0.1 * np.sin(np.pi / 4)])
    assert np.allclose(m[:2, 3], expect)
    assert abs(se3.quat_to_yaw(se3.matrix_to_quat(m[:3, :3])) - np.pi / 4) < 1e-9
    # The inverse lookup composes the other way.
    assert np.allclose(tree.lookup("laser", "odom", 0.5) @ m, np.eye(4), atol=1e-12)


def test_lookup_between_siblings() -> None:
    tree = TransformTree()
    tree.add(_tf(0.0, "base_link", "laser_front", 0.2, 0.0, 0.0, static=True))
    tree.add(_tf(0.0, "base_link", "laser_rear", -0.2, 0.0, np.pi, static=True))
    m = tree.lookup_2d("laser_front", "laser_rear")
    assert np.allclose(m[:2], [-0.4, 0.0])
    assert abs(abs(m[2]) - np.pi) < 1e-9


def test_errors_are_typed() -> None:
    tree = TransformTree(extrapolation=0.05)
    tree.add(_tf(1.0, "odom", "base_link", 0, 0, 0))
    tree.add(_tf(2.0, "odom", "base_link", 1, 0, 0))
    tree.add(_tf(0.0, "map", "other", 0, 0, 0, static=True))
    with pytest.raises(TransformError):
        tree.lookup("odom", "nowhere", 1.5)
    with pytest.raises(TransformError):
        tree.lookup("odom", "base_link", 5.0)
    with pytest.raises(TransformError):
        tree.lookup("map", "base_link", 1.5)
    assert np.allclose(tree.lookup("odom", "base_link", 2.04)[0, 3], 1.0)


def test_out_of_order_dynamic_inserts_are_sorted() -> None:
    tree = TransformTree()
    for t in [2.0, 0.0, 1.0]:
        tree.add(_tf(t, "odom", "base_link", t, 0, 0))
    assert np.isclose(tree.lookup("odom", "base_link", 0.25)[0, 3], 0.25)
