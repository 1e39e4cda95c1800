"""Shared fixtures: where the real data lives (``../shared/data`` beside the repository), and
``surveyor map`` runs shared by every test of a session (``mapped_log``)."""

from __future__ import annotations

import json
import os
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
from hypothesis import settings

# In CI, hypothesis draws the same examples every run: a red CI then means a change, not luck.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

if TYPE_CHECKING:
    from surveyor.core.trajectory import Trajectory

REPO = Path(__file__).resolve().parents[1]
DATA = (REPO / ".." / "shared" / "data").resolve()


@pytest.fixture(scope="session")
def data_dir() -> Path:
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} is absent (CI has it)")
    return DATA


def need(path: Path) -> Path:
    """Skip the calling test with a clear message when a data file is missing."""
    if not path.exists():
        pytest.skip(f"data file {path} is absent (CI has it)")
    return path


# --- one `surveyor map` run per log and options, per session ------------------------------------


@dataclass(frozen=True)
class MapRun:
    """The products of one ``surveyor map LOG -o out --quiet *args`` run.

    Shared by every test that asks for the same log and arguments: read it, never write into
    ``out`` (put a test's own files into its ``tmp_path``). ``report`` is parsed afresh on every
    access, so a test may change the dict it gets.
    """

    log: Path
    args: tuple[str, ...]
    out: Path
    output: str  # what the CLI printed

    @property
    def report(self) -> dict[str, Any]:
        return json.loads((self.out / "report.json").read_text())

    def trajectory(self, name: str = "trajectory.tum") -> Trajectory:
        """``trajectory.tum`` (base_link), or ``scan_poses.tum`` (the scanner's) by name."""
        from surveyor.io.tum import read_tum

        return read_tum(self.out / name)


@dataclass(frozen=True)
class _Outcome:
    out: Path
    exit_code: int
    output: str
    error: str  # the traceback when the command raised (not a clean exit)


class LogMapper:
    """``mapped_log(log, *args)``: the CLI's ``map`` on ``log`` with extra ``args``, run once per
    session for each (resolved log path, args); later calls get the same ``MapRun``.

    A failed run is remembered too: every test asking for it fails with the CLI's output,
    without mapping the log again.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._runs: dict[tuple[str, tuple[str, ...]], _Outcome] = {}

    def __call__(self, log: Path, *args: str) -> MapRun:
        key = (str(Path(log).resolve()), tuple(args))
        if key not in self._runs:
            self._runs[key] = self._run(Path(log), key[1])
        o = self._runs[key]
        assert o.exit_code == 0, f"surveyor map {log} {' '.join(args)}:\n{o.output}{o.error}"
        return MapRun(Path(log), key[1], o.out, o.output)

    def _run(self, log: Path, args: tuple[str, ...]) -> _Outcome:
        from typer.testing import CliRunner

        from surveyor.cli.main import app  # imported here: conftest stays importable alone

        out = self.root / f"{len(self._runs):02d}_{log.stem.replace('.', '_')}"
        r = CliRunner().invoke(app, ["map", str(log), "-o", str(out), "--quiet", *args])
        error = ""
        if r.exc_info is not None and not isinstance(r.exception, SystemExit):
            error = "".join(traceback.format_exception(*r.exc_info))
        return _Outcome(out, r.exit_code, r.output, error)


@pytest.fixture(scope="session")
def mapped_log(tmp_path_factory: pytest.TempPathFactory) -> LogMapper:
    """Factory: ``mapped_log(need(data_dir / "slam2d" / "aces.sort.bag"), "--set", "k=v")``."""
    return LogMapper(tmp_path_factory.mktemp("mapped_logs"))


# --- reading a job's run.mcap ------------------------------------------------------------------

# The topics of a mapping run's run.mcap and their standard ROS 2 schemas
# (surveyor.pipelines.map_mcap), whichever `surveyor map --method` wrote it.
MAP_MCAP_SCHEMAS = {
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/trajectory": "nav_msgs/msg/Path",
}


def mcap_messages(path: Path) -> list[tuple[str, str, bytes, int]]:
    """Every message of an MCAP file as (topic, schema, data, log time), in log-time order,
    read with CRC checks on; the summary's message count must match what was read."""
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        out = [
            (ch.topic, sc.name, m.data, m.log_time)
            for sc, ch, m in reader.iter_messages(log_time_order=True)
        ]
        assert summary.statistics.message_count == len(out)
        return out
