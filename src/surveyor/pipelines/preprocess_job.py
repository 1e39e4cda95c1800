"""The preprocess job (``surveyor preprocess``): a log in, a repaired ROS 2 MCAP and a report out.

Runs :mod:`surveyor.sensors.sensor_pipeline` over the log: one pass estimates each sensor's
clock offset (:func:`~surveyor.pipelines.log_source.prescan_log`), a second repairs fields,
shifts stamps, puts every message in stamp order and adds a virtual IMU where one is missing;
the result is written as a ROS 2 MCAP (``io/ros2_mcap_writer``) whose log times are the
repaired header stamps. Topics whose clocks are far apart are read topic by topic
(:class:`~surveyor.pipelines.log_source.MergedLog`).

Outputs (:func:`output_paths`): ``OUT.mcap`` and ``OUT.report.json`` for an ``.mcap`` name;
``DIR/preprocessed.mcap`` and ``DIR/preprocessed.report.json`` for a folder. The report holds
``clock_offsets`` (topic → seconds added to its stamps), ``clock_sync`` (method, confidence and
how each was found), ``dropped`` and ``reordered`` (topic → count), ``repaired`` (kind of
repair → count), ``removed``, ``virtual_imu``, the reader's skips and the options used.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.errors import ConfigError
from surveyor.io.log_reader import open_log, timed_messages
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.pipelines.log_source import MergedLog, Timed, prescan_log
from surveyor.pipelines.products import Products
from surveyor.sensors.sensor_pipeline import (
    PrescanResult,
    SensorOptions,
    SensorPipeline,
    SensorReport,
)

Progress = Callable[[str, int, int], None]  # (phase, records done, records in all or <= 0)
SCANNING = "scanning clocks"
WRITING = "writing"


class PreprocessConfig(BaseModel):
    """``--config`` files hold a ``sensors:`` section (the one ``surveyor map`` reads too)."""

    model_config = ConfigDict(extra="ignore")  # the same file may configure other jobs
    sensors: SensorOptions = Field(default_factory=SensorOptions)


@dataclass
class PreprocessResult:
    mcap: Path
    report_path: Path
    report: dict[str, Any]  # as written to report_path


def output_paths(out: Path) -> tuple[Path, Path]:
    """``(mcap, report)`` for ``-o``: ``X.mcap`` → ``X.report.json``; a folder → inside it."""
    if out.suffix.lower() == ".mcap" and not out.is_dir():
        return out, out.with_suffix(".report.json")
    return out / "preprocessed.mcap", out / "preprocessed.report.json"


def preprocess_log(
    log: str | Path, out: str | Path, cfg: SensorOptions, progress: Progress | None = None
) -> PreprocessResult:
    """Repair ``log`` into the MCAP :func:`output_paths` names for ``out``, with its report."""
    log = Path(log)
    mcap_path, report_path = output_paths(Path(out))
    if mcap_path.resolve() == log.resolve():
        raise ConfigError(f"{mcap_path}: the output would overwrite the input")
    products = Products(mcap_path.parent)
    t0 = time.perf_counter()
    with open_log(log) as reader:
        pre = prescan_log(reader, cfg, _phase(progress, SCANNING))
        # Both passes read the same records; readers may keep counting across passes.
        first = reader.report
        read_counts, skipped = dict(first.read), dict(first.skipped)
        problems, first_pass = list(first.problems), first.total_read
        opts = cfg.resolved(pre.kinds)
        pipeline = SensorPipeline(opts)
        merged: MergedLog | None = None
        if pre.needs_merge:
            merged = MergedLog(lambda: open_log(log), sorted(pre.kinds), pre.offsets)
            source: Iterable[Timed] = merged.timed_messages()
        else:
            source = timed_messages(reader, opts.topics)

        def done() -> int:
            return merged.total_read() if merged else reader.report.total_read - first_pass

        _write(products.path(mcap_path.name), pipeline, source, pre, done, progress)
    products.record(mcap_path.name)
    rep = pipeline.report
    rep.merged_by_topic = merged is not None
    report = _report_dict(log, mcap_path, rep, pre, opts, read_counts, skipped)
    report["read_problems"] = problems
    report["wall_seconds"] = time.perf_counter() - t0
    products.report(report, name=report_path.name, newline=True)
    return PreprocessResult(mcap_path, report_path, report)


def _phase(progress: Progress | None, phase: str) -> Callable[[int, int], None] | None:
    if progress is None:
        return None
    return lambda done, total: progress(phase, done, total)


def _write(
    mcap_path: Path,
    pipeline: SensorPipeline,
    source: Iterable[Timed],
    pre: PrescanResult,
    done: Callable[[], int],
    progress: Progress | None,
) -> None:
    """The repaired stream into the MCAP, stamped with the repaired header stamps."""
    if progress is not None:
        progress(WRITING, 0, pre.records)
    with Ros2McapWriter(mcap_path) as writer:
        for n, (topic, msg) in enumerate(pipeline.run(source, pre.offsets), 1):
            writer.write(topic, msg, log_time=msg.stamp)
            if progress is not None and n % 5000 == 0:
                progress(WRITING, done(), pre.records)


def _report_dict(
    log: Path,
    mcap_path: Path,
    rep: SensorReport,
    pre: PrescanResult,
    opts: SensorOptions,
    read: dict[str, int],
    skipped: dict[str, int],
) -> dict[str, Any]:
    out: dict[str, Any] = {"input": str(log), "output": str(mcap_path)}
    out.update(rep.to_dict())
    out["late_in_log_order"] = {t: n for t, n in sorted(pre.late.items()) if n}
    out["records_read"] = read
    out["records_skipped"] = skipped
    out["options"] = opts.model_dump(mode="json")
    return _finite(out)


def _finite(x: Any) -> Any:
    if isinstance(x, float):
        return x if x == x and abs(x) != float("inf") else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    return x
