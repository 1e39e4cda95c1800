"""CARMEN log variants: new odometry or zeroed stamps, read back by the CARMEN reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from surveyor.io.carmen import CarmenReader
from surveyor.io.carmen_variant import read_flaser_poses, write_carmen_variant

LOG = [
    "PARAM robot_frontlaser_offset 0.1 nohost 0",
    "ODOM 0 0 0 0 0 0 1.0 host 1.0",
    "FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 1.5 host 1.5",
    "ODOM 0.4 0 0 0 0 0 1.8 host 1.8",
    "FLASER 3 1.1 2.1 3.1 0.5 0 0.1 0.5 0 0.1 2.0 host 2.0",
    "FLASER 3 1.1 broken",
]


def _write(path: Path) -> Path:
    path.write_text("\n".join(LOG) + "\n")
    return path


def test_flaser_poses_are_read_in_file_order(tmp_path: Path) -> None:
    stamps, poses = read_flaser_poses(_write(tmp_path / "a.log"))
    assert np.allclose(stamps, [1.5, 2.0])
    assert np.allclose(poses, [[0, 0, 0], [0.5, 0, 0.1]])


def test_new_odometry_replaces_the_poses_and_the_odom_lines(tmp_path: Path) -> None:
    src = _write(tmp_path / "a.log")
    odom = np.array([[1.0, 2.0, 0.3], [1.5, 2.0, 0.4]])
    assert write_carmen_variant(src, tmp_path / "b.log", odom) == 2
    with CarmenReader(tmp_path / "b.log", corrected=False) as r:
        msgs = list(r.messages())
    scans = [m for t, m in msgs if t == "/scan"]
    assert [len(m.ranges) for m in scans] == [3, 3]
    laser_odom = np.array([m.pose2d for t, m in msgs if t == "/odom_laser"])
    assert np.allclose(laser_odom, odom)
    odom_lines = np.array([m.pose2d for t, m in msgs if t == "/odom"])
    assert np.allclose(odom_lines, odom)  # one ODOM per scan, none of the old ones
    tf = [m for t, m in msgs if t == "/tf_static"]
    assert np.isclose(tf[0].translation[0], 0.1)  # PARAMs kept


def test_zeroed_stamps_are_mapped_in_file_order(tmp_path: Path) -> None:
    src = _write(tmp_path / "a.log")
    write_carmen_variant(src, tmp_path / "z.log", zero_stamps=True)
    assert all(
        line.split()[-1] == "0" for line in (tmp_path / "z.log").read_text().splitlines()[1:]
    )
    with CarmenReader(tmp_path / "z.log") as r:
        stamps = [m.stamp for _, m in r.messages(["/scan", "/odom"])]
    assert len(stamps) == 4 and np.all(np.diff(stamps) > 0)
