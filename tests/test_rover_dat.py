"""BreezySLAM rover .dat logs: counts, scan geometry, and scans consistent with wheel odometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from surveyor.core import se2
from surveyor.io.log_reader import open_log
from surveyor.io.rover_dat import ROVER_WHEELS, RoverDatReader
from tests.conftest import need


def test_rover_counts_and_geometry(data_dir: Path) -> None:
    path = need(data_dir / "laser" / "rover_exp1.dat")
    with open_log(path) as r:
        assert isinstance(r, RoverDatReader)
        assert {t.name: t.count for t in r.topics()}["/scan"] == 756  # wc -l
        msgs = list(r.messages())
    scans = [m for t, m in msgs if t == "/scan"]
    wheels = [m for t, m in msgs if t == "/wheels"]
    assert len(scans) == len(wheels) == 756 and r.report.total_skipped == 0
    s = scans[0]
    assert len(s.ranges) == 682
    assert s.angle_min == pytest.approx(math.radians(-119.53125))
    assert s.angles[-1] == pytest.approx(math.radians(119.8828125))
    assert scans[-1].stamp - scans[0].stamp == pytest.approx(74.6, abs=0.1)
    assert wheels[0].left_ticks == 29221 and wheels[0].right_ticks == 25178


def test_rover_bad_line(tmp_path: Path) -> None:
    good = " ".join(["1000", "0", "5", "6"] + ["0"] * 20 + ["1000"] * 682 + ["0"])
    p = tmp_path / "x.dat"
    p.write_text(good + "\nshort line\n" + good.replace("1000", "2000", 1) + "\n")
    with RoverDatReader(p) as r:
        scans = [m for t, m in r.messages(["/scan"])]
    assert len(scans) == 2 and r.report.total_skipped == 1
    assert "line 2" in r.report.problems[0]
    np.testing.assert_allclose(scans[0].ranges, 1.0)


def test_rover_scans_agree_with_wheel_odometry(data_dir: Path) -> None:
    """Scans 3 apart, placed by dead reckoning, overlap well with counter-clockwise beam
    angles and clearly worse when mirrored (so the beam order is right)."""
    path = need(data_dir / "laser" / "rover_exp1.dat")
    with RoverDatReader(path) as r:
        msgs = list(r.messages(["/scan", "/wheels"]))
    scans = [m for t, m in msgs if t == "/scan"]
    ticks = np.array([(m.left_ticks, m.right_ticks) for t, m in msgs if t == "/wheels"], float)
    k = 2 * math.pi * ROVER_WHEELS["wheel_radius"] / ROVER_WHEELS["ticks_per_rev"]
    dl, dr = (np.diff(ticks, axis=0) * k).T
    poses = [np.zeros(3)]
    for a, b in zip(dl, dr, strict=True):
        poses.append(
            se2.compose(poses[-1], [(a + b) / 2, 0.0, (b - a) / (2 * ROVER_WHEELS["half_axle"])])
        )
    err = {}
    for mirror in (False, True):
        p90 = []
        for i in range(0, len(scans) - 3, 6):
            pts = []
            for j in (i, i + 3):
                q = scans[j].to_points()
                if mirror:
                    q[:, 1] *= -1
                q[:, 0] += 0.145
                pts.append(se2.transform_points(poses[j], q))
            p90.append(np.median(cKDTree(pts[0]).query(pts[1])[0]))
        err[mirror] = float(np.percentile(p90, 90))
    assert err[False] < 0.15
    assert err[True] > 1.5 * err[False]


def test_open_log_ignores_options_of_other_formats(tmp_path: Path) -> None:
    # `surveyor map` passes the bag reader's `echo` to every log; a .dat must still open.
    good = " ".join(["1000", "0", "5", "6"] + ["0"] * 20 + ["1000"] * 682 + ["0"])
    p = tmp_path / "x.dat"
    p.write_text(good + "\n")
    with open_log(p, echo="last") as r:
        assert [t for t, _ in r.messages(["/scan"])] == ["/scan"]
