"""Point-to-point ICP against the voxel hash map: a real LiDAR pair and synthetic rigid motions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.mapping3d.registration import align_points_to_map
from surveyor.mapping3d.se3_kernels import se3_exp
from surveyor.mapping3d.voxel_downsample import voxel_downsample
from surveyor.mapping3d.voxel_hash_map import VoxelHashMap
from tests.conftest import need
from tests.lidar_scenes import street


def read_ply_xyz(path: Path) -> np.ndarray:
    """x y z of a binary little-endian PLY whose vertices are float32 properties only."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in header
    n = int(next(h for h in header if h.startswith("element vertex")).split()[2])
    props = [h for h in header if h.startswith("property")]
    assert all(p.split()[1] == "float" for p in props)
    rows = np.frombuffer(data, dtype="<f4", count=n * len(props), offset=end)
    return rows.reshape(n, len(props))[:, :3].astype(np.float64)


def _errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    e = np.linalg.solve(truth, estimate)
    angle = np.degrees(np.arccos(np.clip((np.trace(e[:3, :3]) - 1) / 2, -1, 1)))
    return float(np.linalg.norm(e[:3, 3])), float(angle)


def _map_of(points: np.ndarray, voxel: float) -> VoxelHashMap:
    m = VoxelHashMap(voxel, 20)
    m.add_points(voxel_downsample(points, 0.5 * voxel))
    return m


def test_the_small_gicp_pair_is_registered_to_its_reference(data_dir: Path) -> None:
    d = data_dir / "3d" / "registration"
    source = read_ply_xyz(need(d / "source.ply"))
    target = read_ply_xyz(need(d / "target.ply"))
    truth = np.loadtxt(need(d / "T_target_source.txt"))
    result = align_points_to_map(
        voxel_downsample(source, 1.5), _map_of(target, 1.0), np.eye(4), 3.0, (1 / 3) ** 2
    )
    trans, rot = _errors(result.pose, truth)
    assert result.converged
    # small_gicp's own GICP on this pair: 7.0 mm, 0.33° (benchmarks/bench_lidar_odometry.py)
    assert trans < 0.01 and rot < 0.35, (trans, rot)


WORLD = street(np.random.default_rng(7))


@settings(max_examples=12, deadline=None)
@given(
    st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3),
    st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3),
    st.integers(0, 2**32 - 1),
)
def test_a_rigid_motion_is_recovered(t: list[float], w: list[float], seed: int) -> None:
    """Up to 0.5 m and 5° between two noisy half-samplings of the same street (σ = 1 m)."""
    rng = np.random.default_rng(seed)
    truth = se3_exp(np.array([*t, *w]))
    near = WORLD[np.linalg.norm(WORLD[:, :2], axis=1) < 30]
    a = near[rng.random(len(near)) < 0.5]
    b = near[rng.random(len(near)) < 0.5]
    b = (b - truth[:3, 3]) @ truth[:3, :3] + rng.normal(0, 0.01, b.shape)  # seen from truth
    result = align_points_to_map(
        voxel_downsample(b, 0.75), _map_of(a, 0.5), np.eye(4), 3.0, (1.0 / 3) ** 2
    )
    trans, rot = _errors(result.pose, truth)
    assert trans < 0.02 and rot < 0.1, (trans, rot)


def test_the_robust_kernel_resists_outliers() -> None:
    """Unrelated points (twice the street's, after downsampling) within reach of the map:
    the Geman-McClure kernel at σ/3 errs well below plain least squares (about half)."""
    rng = np.random.default_rng(8)
    near = WORLD[np.linalg.norm(WORLD[:, :2], axis=1) < 40]
    truth = se3_exp(np.array([0.3, -0.1, 0.02, 0.0, 0.0, 0.03]))
    b = (near[::2] - truth[:3, 3]) @ truth[:3, :3]
    junk = rng.uniform(-30, 30, (len(b) // 3, 3))
    source = voxel_downsample(np.vstack([b, junk]), 0.75)
    target = _map_of(near[1::2], 0.5)
    robust = _errors(
        align_points_to_map(source, target, np.eye(4), 1.5, (0.5 / 3) ** 2).pose, truth
    )
    plain = _errors(align_points_to_map(source, target, np.eye(4), 1.5, 1e6).pose, truth)
    assert robust[0] < 0.03 and robust[0] < 0.9 * plain[0], (robust, plain)


def test_an_empty_map_returns_the_guess() -> None:
    guess = se3_exp(np.array([1.0, 0, 0, 0, 0, 0.1]))
    r = align_points_to_map(np.ones((10, 3)), VoxelHashMap(1.0, 5), guess, 1.0, 0.1)
    np.testing.assert_array_equal(r.pose, guess)
    assert r.iterations == 0 and not r.converged
