"""TUM and KITTI trajectory files: real files, bad rows, round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from surveyor.core import se3
from surveyor.core.errors import InputError
from surveyor.core.trajectory import Trajectory
from surveyor.io.read_report import ReadReport
from surveyor.io.tum import read_kitti, read_tum, write_kitti, write_tum
from tests.conftest import need


def test_tum_real_files(data_dir: Path) -> None:
    d = data_dir / "trajectories"
    # wc -l: 3003 lines, grep -c '^#': 3 comments -> 3000 poses; rgbdslam: 789 - 1 = 788
    report = ReadReport("gt")
    gt = read_tum(need(d / "freiburg1_xyz-groundtruth.txt"), report)
    assert len(gt) == 3000 and report.total_skipped == 0 and report.read["poses"] == 3000
    assert gt.stamps[0] == 1305031098.6659
    np.testing.assert_array_equal(gt.positions[0], [1.3563, 0.6305, 1.6380])
    q = np.array([0.6132, 0.5962, -0.3311, -0.3986])
    np.testing.assert_allclose(gt.quats[0], q / np.linalg.norm(q))
    est = read_tum(need(d / "freiburg1_xyz-rgbdslam.txt"))
    assert len(est) == 788
    assert np.all(np.diff(est.stamps) > 0)


def test_kitti_real_files(data_dir: Path) -> None:
    d = data_dir / "trajectories"
    poses = need(d / "KITTI_00_gt.txt")
    gt = read_kitti(poses, need(d / "KITTI_00_gt_times.txt"))
    raw = np.loadtxt(poses).reshape(-1, 3, 4)
    assert len(gt) == 4541 == len(raw)
    assert gt.stamps[0] == 0.0 and gt.stamps[-1] == pytest.approx(470.5816)
    np.testing.assert_array_equal(gt.positions, raw[:, :, 3])
    np.testing.assert_allclose(se3.quat_to_matrix(gt.quats), raw[:, :, :3], atol=1e-6)
    assert 3700 < gt.path_length() < 3750  # KITTI 00 is about 3.7 km
    orb = read_kitti(need(d / "KITTI_00_ORB.txt"))
    np.testing.assert_array_equal(orb.stamps, np.arange(4541))


def test_tum_bad_rows(tmp_path: Path) -> None:
    p = tmp_path / "t.txt"
    p.write_text(
        "# t x y z qx qy qz qw\n"  # 1
        "1 0 0 0 0 0 0 1\n"  # 2
        "\n"  # 3
        "2 0 0 0 0 0 1\n"  # 4: 7 numbers
        "3 0 0 zero 0 0 0 1\n"  # 5
        "4 0 0 inf 0 0 0 1\n"  # 6
        "5 0 0 0 0 0 0 0\n"  # 7: zero quaternion
        "6 1 2 3 0 0 0 2\n"  # 8: ok (normalised)
        "7 1 2 3 0 0 0 1 9\n"  # 9: 9 numbers
    )
    report = ReadReport(str(p))
    t = read_tum(p, report)
    np.testing.assert_array_equal(t.stamps, [1, 6])
    np.testing.assert_array_equal(t.quats[1], [0, 0, 0, 1])
    assert report.total_skipped == 5
    lines = sorted(int(m.split("record line ")[1].split(":")[0]) for m in report.problems)
    assert lines == [4, 5, 6, 7, 9]
    with pytest.raises(InputError) as e:
        read_tum(p, strict=True)
    assert e.value.record == "line 4"
    p.write_text("# only a comment\n")
    with pytest.raises(InputError):
        read_tum(p)


def test_kitti_bad_row_keeps_time_pairing(tmp_path: Path) -> None:
    eye = "1 0 0 {x} 0 1 0 0 0 0 1 0\n"
    p = tmp_path / "k.txt"
    p.write_text(eye.format(x=0) + "garbage row\n" + eye.format(x=2) + eye.format(x=3))
    times = tmp_path / "times.txt"
    times.write_text("0.0\n0.1\n0.2\n0.3\n")
    report = ReadReport(str(p))
    t = read_kitti(p, times, report)
    np.testing.assert_array_equal(t.stamps, [0.0, 0.2, 0.3])
    np.testing.assert_array_equal(t.positions[:, 0], [0, 2, 3])
    assert report.total_skipped == 1
    times.write_text("0.0\n0.1\n")
    with pytest.raises(InputError):
        read_kitti(p, times)


finite = st.floats(-1e9, 1e9, allow_nan=False, allow_subnormal=False)


@settings(max_examples=50, deadline=None)
@given(
    stamps=arrays(np.float64, st.integers(1, 20), elements=st.floats(0, 2e9)),
    seed=st.integers(0, 2**32 - 1),
)
def test_tum_roundtrip(
    tmp_path_factory: pytest.TempPathFactory, stamps: np.ndarray, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    n = len(stamps)
    pos = rng.normal(size=(n, 3)) * 10.0 ** rng.integers(-6, 6, size=(n, 1))
    traj = Trajectory(stamps, pos, rng.normal(size=(n, 4)))
    p = tmp_path_factory.mktemp("tum") / "t.tum"
    write_tum(p, traj, header="t x y z qx qy qz qw\nsecond line")
    back = read_tum(p)
    np.testing.assert_array_equal(back.stamps, traj.stamps)
    np.testing.assert_array_equal(back.positions, traj.positions)
    np.testing.assert_allclose(back.quats, traj.quats, rtol=0, atol=1e-15)


@settings(max_examples=30, deadline=None)
@given(
    pos=arrays(np.float64, (5, 3), elements=finite),
    seed=st.integers(0, 2**32 - 1),
)
def test_kitti_roundtrip(
    tmp_path_factory: pytest.TempPathFactory, pos: np.ndarray, seed: int
) -> None:
    q = np.random.default_rng(seed).normal(size=(5, 4))
    traj = Trajectory(np.arange(5) * 0.1, pos, q)
    d = tmp_path_factory.mktemp("kitti")
    write_kitti(d / "p.txt", traj, d / "t.txt")
    back = read_kitti(d / "p.txt", d / "t.txt")
    np.testing.assert_array_equal(back.stamps, traj.stamps)
    np.testing.assert_array_equal(back.positions, traj.positions)
    np.testing.assert_allclose(back.matrices()[:, :3, :3], traj.matrices()[:, :3, :3], atol=1e-12)
