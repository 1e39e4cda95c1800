"""``surveyor map``'s viewing products: ``run.mcap`` (valid MCAP, standard ROS 2 schemas,
the final map, every scan, tf and the trajectory) and ``map.png`` with overlays by default."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.messages import LaserScan
from surveyor.pipelines.map_mcap import matched_scans
from tests.conftest import MAP_MCAP_SCHEMAS, LogMapper, MapRun, mcap_messages

TYPES = get_typestore(Stores.ROS2_HUMBLE)


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim_office")
    r = CliRunner().invoke(
        app, ["sim", "office", "-o", str(out), "--seed", "1", "--set", "duration=15"]
    )
    assert r.exit_code == 0, r.output
    return out


@pytest.fixture(scope="module")
def run(sim_log: Path, mapped_log: LogMapper) -> MapRun:
    return mapped_log(sim_log)


@pytest.fixture(scope="module")
def plain(sim_log: Path, mapped_log: LogMapper) -> MapRun:
    return mapped_log(sim_log, "--plain-map", "--no-mcap")


def test_run_mcap_is_valid_with_the_standard_schemas(run: MapRun) -> None:
    msgs = mcap_messages(run.out / "run.mcap")
    topics = {t: s for t, s, _, _ in msgs}
    assert topics == MAP_MCAP_SCHEMAS
    counts = Counter(t for t, *_ in msgs)
    n = len(run.trajectory())
    assert counts["/tf"] == n and counts["/scan"] == n == run.report["scans_used"]
    assert counts["/map"] == counts["/tf_static"] == counts["/trajectory"] == 1
    times = [t for *_, t in msgs]
    assert times == sorted(times)


def _first(run: MapRun, topic: str) -> object:
    for t, schema, data, _ in mcap_messages(run.out / "run.mcap"):
        if t == topic:
            return TYPES.deserialize_cdr(data, schema)
    raise AssertionError(f"no {topic}")


def test_messages_deserialize_and_hold_the_products(run: MapRun) -> None:
    traj = run.trajectory()
    grid = _first(run, "/map")
    from surveyor.io.map_files import read_map

    occ = read_map(run.out / "map.yaml")
    assert (grid.info.width, grid.info.height) == (occ.width, occ.height)  # type: ignore[attr-defined]
    assert grid.info.resolution == pytest.approx(occ.resolution)  # type: ignore[attr-defined]
    path = _first(run, "/trajectory")
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])  # type: ignore[attr-defined]
    np.testing.assert_allclose(xy, traj.se2()[:, :2], atol=1e-4)
    tf = _first(run, "/tf").transforms[0]  # type: ignore[attr-defined]
    assert (tf.header.frame_id, tf.child_frame_id) == ("map", "base_link")
    assert tf.transform.translation.x == pytest.approx(traj.se2()[0, 0], abs=1e-4)
    static = _first(run, "/tf_static").transforms[0]  # type: ignore[attr-defined]
    scan = _first(run, "/scan")
    assert static.child_frame_id == scan.header.frame_id  # type: ignore[attr-defined]
    assert len(scan.ranges) > 0  # type: ignore[attr-defined]


def test_map_png_has_overlays_by_default(run: MapRun, plain: MapRun) -> None:
    from PIL import Image

    default, bare = run.out / "map.png", plain.out / "map.png"
    assert default.is_file() and bare.is_file()
    assert default.read_bytes() != bare.read_bytes()
    a, b = Image.open(default), Image.open(bare)
    assert a.size != b.size  # the figure (axes, margins) vs one pixel per cell
    assert not (plain.out / "run.mcap").exists()


def test_matched_scans_pairs_stamps_and_leaves_gaps() -> None:
    def scan(t: float) -> LaserScan:
        return LaserScan(t, "laser", 0.0, 0.1, np.ones(3, dtype=np.float32))

    kept = [scan(0.2), scan(0.0), scan(0.1)]
    got = matched_scans(np.array([0.0, 0.1, 0.15, 0.2]), kept)
    assert [None if s is None else s.stamp for s in got] == [0.0, 0.1, None, 0.2]
    assert matched_scans(np.array([1.0]), []) == [None]


def test_report_page_of_the_mapping_run(run: MapRun, tmp_path: Path) -> None:
    import base64

    from surveyor.pipelines.run_report import write_run_report

    page = write_run_report(run.out, tmp_path / "report.html").read_text()
    assert base64.b64encode((run.out / "map.png").read_bytes()).decode() in page
    assert f">{run.report['scans_used']}<" in page and "run.mcap" in page
