"""The mapping job (``surveyor map``): a log in, a map, trajectories and a report out.

The steps: open the log and pick its topics (:mod:`surveyor.pipelines.log_source`); measure the
scan stamps and choose the profile (:mod:`surveyor.pipelines.profiles`); feed every message
through the sensors layer into the :class:`~surveyor.mapping.map_builder.MapBuilder`; write the
products (:mod:`surveyor.pipelines.products`): ``config.yaml`` as used, ``trajectory.tum``
(base_link), ``scan_poses.tum`` (the scanner), ``map.yaml`` + ``map.pgm`` + ``map.png`` and
``report.json``.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from surveyor.core.errors import InputError
from surveyor.core.trajectory import Trajectory
from surveyor.mapping.local_slam_stream import PhaseProgress, ScanProgress
from surveyor.mapping.map_builder import MapBuilder, MapResult
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_state import MapState
from surveyor.pipelines.log_profile import choose_inputs
from surveyor.pipelines.log_source import LogSource, time_window
from surveyor.pipelines.map_feed import (
    MapTopics,
    feed,
    map_inputs,
    pick_scan_topic,
    pick_topics,
)
from surveyor.pipelines.map_mcap import ScanKeeper, write_map_views
from surveyor.pipelines.map_resume import load_frozen_state, resume_point, resumed_result
from surveyor.pipelines.odometry_led_trial import (
    TRIAL_PHASE,
    ClosureHistory,
    ClosureRate,
    TrialVerdict,
    Watch,
    run_trial,
    wants_trial,
)
from surveyor.pipelines.products import Products
from surveyor.pipelines.profiles import (
    AUTO,
    ProfileChoice,
)
from surveyor.pipelines.read_loss import read_loss
from surveyor.pipelines.run_timeline import DEFAULT_EVERY, RunTimeline
from surveyor.pipelines.scan_filters import scan_filter

if TYPE_CHECKING:
    from surveyor.mapping.hector_slam import HectorOptions

Progress = Callable[[int, int, float], None]  # scans done, scans total, log seconds done


@dataclass
class MappingResult:
    trajectory: Trajectory  # one row per scan, tracking frame in the map frame
    report: dict[str, object]
    warnings: list[str] = field(default_factory=list)
    profile: ProfileChoice | None = None


def map_log(
    path: str | Path | Sequence[str | Path],
    out_dir: str | Path,
    config: MapConfig | None = None,
    progress: Progress | None = None,
    profile: str = AUTO,
    on_profile: Callable[[ProfileChoice], None] | None = None,
    on_phase: PhaseProgress | None = None,
    timeline_every: int = DEFAULT_EVERY,
    method: str = "graph",
    hector: HectorOptions | None = None,
    stop: Callable[[], bool] | None = None,
    add_to: str | Path | None = None,
    resume: str | Path | None = None,
) -> MappingResult:
    """Run SLAM on a log (or several, one trajectory each, into one map) and write the
    products into ``out_dir``. ``add_to``: a ``surveyor map`` folder whose saved state the
    logs' trajectories join (its trajectories held fixed). ``stop()`` true (a signal, say):
    reading stops there, and what was read is mapped and written as usual, the report saying
    where it stopped. ``resume``: the folder of such a stopped run of the same log: its state is
    added to (as ``add_to``) and the log is read on from the first scan after where it stopped,
    as a new trajectory.

    Every ``timeline_every`` scans the run's cost, memory and map size are sampled into the
    report's ``timeline`` (:mod:`surveyor.pipelines.run_timeline`; 0: not recorded).
    ``method``: ``graph`` (this job), or a comparison baseline, ``hector`` (with ``hector``'s
    options) or ``odometry`` (:mod:`surveyor.pipelines.baseline_map_job`: same products)."""
    paths = [Path(p) for p in ([path] if isinstance(path, (str, Path)) else path)]
    if method != "graph":
        if len(paths) != 1:
            raise InputError(str(paths[1]), f"--method {method} maps one log at a time")
        from surveyor.pipelines.baseline_map_job import baseline_map_log

        return baseline_map_log(
            paths[0], out_dir, method, config, progress, profile, on_profile, hector
        )
    skip_until = None
    if resume is not None:
        add_to, skip_until = Path(resume), resume_point(Path(resume), paths)
    frozen = None if add_to is None else load_frozen_state(Path(add_to), Path(out_dir))
    return _map_graph(
        paths,
        out_dir,
        config,
        progress,
        profile,
        on_profile,
        on_phase,
        timeline_every,
        stop,
        frozen,
        skip_until,
        None if resume is None else Path(resume),
    )


@dataclass
class _LogRead:
    """What reading one log gave, besides the builder's state."""

    path: Path
    topics: MapTopics
    scans_read: int
    read_report: Any
    sensor_report: dict[str, Any]
    loss: str
    kept: ScanKeeper
    first_scan: int  # index of its first scan among all the builder's scans
    scan_stamps: Any  # every stamp on its scan topic, as read before mapping


@dataclass
class _MapRun:
    """One pass of graph SLAM over the logs, not yet written."""

    cfg: MapConfig
    builder: MapBuilder
    reads: list[_LogRead]
    result: MapResult
    timeline: RunTimeline


def _map_graph(
    paths: list[Path],
    out_dir: str | Path,
    config: MapConfig | None,
    progress: Progress | None,
    profile: str,
    on_profile: Callable[[ProfileChoice], None] | None,
    on_phase: PhaseProgress | None,
    timeline_every: int,
    stop: Callable[[], bool] | None = None,
    frozen: MapState | None = None,
    skip_until: float | None = None,
    resumed_from: Path | None = None,
) -> MappingResult:
    """Graph SLAM (``--method graph``); with several logs, one trajectory each, the profile
    chosen from the first. The odometry-led trial (:mod:`surveyor.pipelines.odometry_led_trial`)
    maps the logs a second time when the profile asks for it."""
    user_cfg = config or MapConfig()
    wall0 = time.perf_counter()
    products = Products(out_dir)

    def build(
        cfg: MapConfig,
        watch: Watch,
        first: LogSource | None = None,
        trial: bool = True,  # a trial stopped by the user is abandoned, not mapped in part
    ) -> _MapRun | None:
        run = (cfg, first, known, progress, on_phase, timeline_every, stop, watch, frozen)
        return _build(paths, *run, skip_until, abandon_on_stop=trial)

    history = ClosureHistory()
    with LogSource(paths[0], echo=user_cfg.input.echo) as src:
        scan_stamps, stamps, choice, cfg, topics = choose_inputs(src, user_cfg, profile)
        if on_profile is not None:
            on_profile(choice)
        known = {paths[0]: scan_stamps}
        run = build(cfg, history.record, src, trial=False)
    assert run is not None  # only a trial is abandoned
    known.update((r.path, r.scan_stamps) for r in run.reads)  # the trial reads them again
    interrupted = _interruption(paths, run.reads, run.builder, stop)  # before any trial
    trial: TrialVerdict | None = None
    asked, has_odometry = cfg.input.odometry_led_trial, topics.odometry is not None
    if not interrupted and wants_trial(asked, choice, has_odometry, frozen is not None):
        if on_phase is not None:
            on_phase(TRIAL_PHASE)
        outcome = run_trial(choice, user_cfg, build, lambda r: r.result.stats, run, history)
        if not (stop is not None and stop()):  # a trial cut short says nothing
            run = outcome.run or run
            choice, trial = outcome.choice, outcome.verdict
        if on_profile is not None:
            on_profile(choice)
    cfg, builder, reads, result = run.cfg, run.builder, run.reads, run.result
    products.config(cfg)  # as used, with the profile
    if frozen is not None and resumed_from is not None:  # resumed: the whole log's trajectory
        result = resumed_result(result, builder, frozen, resumed_from)
    _write_products(products, cfg, builder, result, reads)
    scans_read, wall = sum(r.scans_read for r in reads), time.perf_counter() - wall0
    report = _report(reads[0].path, cfg, reads[0].topics, choice, result, scans_read, wall)
    warnings = _log_warnings(reads, result)
    summary = _read_summary(reads, warnings, result.skipped)
    report.update(summary, timeline=run.timeline.to_report())
    report["interrupted"] = interrupted
    report["scan_stamp_burst_fraction"] = stamps.burst_fraction
    report["scan_spacing"] = None if stamps.spacing is None else asdict(stamps.spacing)
    report["scan_return_share"] = stamps.return_share
    report["odometry_led_trial"] = None if trial is None else trial.to_report()
    products.report(report)
    return MappingResult(result.trajectory, report, warnings, choice)


def _build(
    paths: list[Path],
    cfg: MapConfig,
    first: LogSource | None,
    known_stamps: dict[Path, Any],
    progress: Progress | None,
    on_phase: PhaseProgress | None,
    timeline_every: int,
    stop: Callable[[], bool] | None,
    watch: Watch,
    frozen: MapState | None,
    skip_until: float | None,
    abandon_on_stop: bool = False,
) -> _MapRun | None:
    """Every log into a new builder, and its finished result (``first``: the first log, open;
    ``known_stamps``: scan stamps already read). ``watch(scans read, closures so far)`` true:
    reading stops and the run is abandoned (None); so does a user's ``stop()`` with
    ``abandon_on_stop``, else what was read is mapped."""
    builder: MapBuilder | None = None
    timeline = RunTimeline(every=timeline_every)
    reads: list[_LogRead] = []
    watched = False

    seen = -1  # scans the watch last looked at: it is asked once per scan, not per message

    def halt() -> bool:
        nonlocal watched, seen
        if stop is not None and stop():
            return True
        if builder is not None and not watched and len(builder.scan_stamps) != seen:
            seen, g = len(builder.scan_stamps), builder.graph
            watched = watch(seen, ClosureRate(g.num_loop_closures, g.builder.searched))
        return watched

    for path in paths:
        if reads and halt():
            break
        opened = first if path == paths[0] else None
        with nullcontext(opened) if opened else LogSource(path, echo=cfg.input.echo) as src:
            scan = pick_scan_topic(src, cfg)
            scan_stamps = known_stamps.get(path)
            scan_stamps = src.stamps(scan) if scan_stamps is None else scan_stamps
            topics = pick_topics(src, cfg, scan)
            inputs = map_inputs(cfg, src, topics, scan_filter(cfg.sensors))
            on_scan = _on_scan(timeline, progress, src.count(topics.scan))
            if builder is None:
                builder = MapBuilder(
                    cfg, inputs, on_scan, on_phase, frozen, hold=skip_until is None
                )
                timeline.builder = builder
                builder.trajectory_starts = trajectory_cuts(scan_stamps, cfg.input.split)
            else:
                builder.progress = on_scan
                builder.start_log(inputs)
            reads.append(_read(builder, src, cfg, topics, scan_stamps, path, halt, skip_until))
    assert builder is not None
    if watched or (abandon_on_stop and stop is not None and stop()):
        return None
    timeline.sample_end()  # every scan matched, before the final phase
    for r, (first_row, end) in zip(reads, _log_rows(reads, len(builder.scan_stamps)), strict=True):
        if end == first_row:
            raise InputError(str(r.path), f"no usable scans on {r.topics.scan}")
    result = builder.finish()
    timeline.finished()
    return _MapRun(cfg, builder, reads, result, timeline)


def _read(
    builder: MapBuilder,
    src: LogSource,
    cfg: MapConfig,
    topics: MapTopics,
    scan_stamps: Any,
    path: Path,
    stop: Callable[[], bool] | None,
    skip_until: float | None = None,
) -> _LogRead:
    """Every message of one log into the builder (those stamped after ``skip_until`` only,
    static transforms always), and what reading it gave."""
    first = len(builder.scan_stamps)
    messages = src.stream(cfg.sensors, topics.streamed())
    window = time_window(messages, cfg.input.start, cfg.input.end)
    if skip_until is not None:
        window = (
            (t, m)
            for t, m in window
            if getattr(m, "static", False) or float(getattr(m, "stamp", 0.0)) > skip_until
        )
    kept = ScanKeeper(topics.scan, cfg.output.write_mcap)  # the scans, for run.mcap
    scans_read = feed(builder, kept.wrap(window), topics.scan, stop)
    builder.drain()
    loss = read_loss(src.read_report, topics.scan, scan_stamps, src.count(topics.scan))
    return _LogRead(
        path, topics, scans_read, src.read_report, src.sensor_report, loss, kept, first, scan_stamps
    )


def _write_products(
    products: Products,
    cfg: MapConfig,
    builder: MapBuilder,
    result: MapResult,
    reads: list[_LogRead],
) -> None:
    """Trajectories (one pair of files per log when there are several), map, views, state."""
    if len(reads) == 1:
        products.trajectory(result.trajectory, "trajectory.tum")
        # The scanner's own poses: what ground truth given as laser poses (relations files,
        # CARMEN's FLASER lines) measures; differs from trajectory.tum by the mount.
        products.trajectory(result.scan_poses, "scan_poses.tum")
        if result.graph_scan_poses is not None:  # what the refinement started from
            products.trajectory(result.graph_scan_poses, "scan_poses_graph.tum")
    else:
        for k, (a, b) in enumerate(_log_rows(reads, len(result.trajectory))):
            products.trajectory(result.trajectory.subset(np.arange(a, b)), f"trajectory_{k}.tum")
            products.trajectory(result.scan_poses.subset(np.arange(a, b)), f"scan_poses_{k}.tum")
    products.occupancy(result.grid, png=cfg.output.write_png)
    if len(reads) == 1:  # map.png overlays, run.mcap
        scans = reads[0].kept.scans
        write_map_views(products, cfg, result.trajectory, result.scan_poses, result.grid, scans)
    else:  # map.png with every trajectory; no run.mcap: the logs' times may overlap
        rows = _log_rows(reads, len(result.trajectory))
        parts = [result.trajectory.subset(np.arange(a, b)) for a, b in rows]
        write_map_views(products, cfg, parts, None, result.grid, [])
    products.arrays(builder.state().to_arrays(), "state.npz")


def _interruption(
    paths: list[Path], reads: list[_LogRead], builder: MapBuilder, stop: Callable[[], bool] | None
) -> dict[str, Any] | None:
    """Where reading stopped when asked to (None: every log was read to its end)."""
    if stop is None or not stop():
        return None
    last = reads[-1]
    return {
        "log": str(last.path),
        "last_scan_stamp": builder.scan_stamps[-1] if builder.scan_stamps else None,
        "scans_read": last.scans_read,
        "logs_not_read": [str(p) for p in paths[len(reads) :]],
    }


def _log_rows(reads: list[_LogRead], total: int) -> list[tuple[int, int]]:
    """Each log's rows (first, end) among the builder's scans."""
    starts = [r.first_scan for r in reads]
    return list(zip(starts, [*starts[1:], total], strict=True))


def _log_warnings(reads: list[_LogRead], result: MapResult) -> list[str]:
    warnings = [f"{reads[-1].path}: {w}" for w in result.warnings]
    for r in reversed(reads):
        if r.loss:
            warnings.insert(0, f"{r.path}: damaged log: {r.loss}")
        repairs = repair_summary(r.sensor_report)
        if repairs:
            warnings.append(f"{r.path}: sensor repairs: {repairs}")
    return warnings


def _read_summary(
    reads: list[_LogRead], warnings: list[str], builder_skipped: Counter[str]
) -> dict[str, Any]:
    """The report's reading part: the first log's sensors, every log's counts."""
    sr = reads[0].sensor_report
    skipped = Counter[str](builder_skipped)
    for r in reads:
        skipped.update(r.read_report.skipped)
    out: dict[str, Any] = {
        "messages_skipped": dict(skipped),
        "problems": [p for r in reads for p in r.read_report.problems][:20],
        "read_loss": "; ".join(r.loss for r in reads if r.loss),
        "clock_offsets": sr["clock_offsets"],
        "dropped": sr["dropped"],
        "reordered": sr["reordered"],
        "sensors": sr,
        "warnings": warnings,
    }
    if len(reads) > 1:
        out["logs"] = [
            {"input": str(r.path), "scan_topic": r.topics.scan, "scans_read": r.scans_read}
            for r in reads
        ]
    return out


def trajectory_cuts(scan_stamps: Any, parts: int) -> list[float]:
    """Stamps at which the log is cut into ``parts`` trajectories of equal duration."""
    t = np.asarray(scan_stamps, dtype=np.float64)
    t = t[np.isfinite(t)]
    if parts <= 1 or len(t) < 2:
        return []
    t0, t1 = float(t.min()), float(t.max())
    return [t0 + (t1 - t0) * k / parts for k in range(1, parts)]


def _on_scan(timeline: RunTimeline, progress: Progress | None, total: int) -> ScanProgress:
    """The builder's per-scan callback: the timeline's sample and the caller's progress."""

    def on_scan(done: int, sec: float) -> None:
        timeline(done, sec)
        if progress is not None:
            progress(done, total, sec)

    return on_scan


def _report(
    path: Path,
    cfg: MapConfig,
    topics: MapTopics,
    choice: ProfileChoice,
    result: MapResult,
    scans_read: int,
    wall: float,
) -> dict[str, Any]:
    stats = dict(result.stats)
    gravity = stats.pop("gravity_alignment")
    if isinstance(gravity, dict):
        gravity = {"imu_topic": topics.gravity_imu, **gravity}
    log_seconds = float(stats["log_seconds"])  # type: ignore[arg-type]
    return {
        "method": "graph",
        "input": str(path),
        "profile": choice.name,
        "profile_reasons": choice.reasons,
        "profile_keys": choice.changed,
        "scan_topic": topics.scan,
        "odom_topic": topics.odometry,
        "imu_topic": topics.fused_imu or topics.rotation_imu,
        "scans_read": scans_read,
        **stats,
        "wall_seconds": wall,
        "real_time_factor": log_seconds / wall if wall > 0 else None,
        "odometry_constraints": cfg.input.odometry_constraints if topics.odometry else None,
        "gravity_alignment": gravity,
    }


def repair_summary(rep: dict[str, Any]) -> str:
    """One line of what the sensors layer changed, empty when nothing."""
    parts = [f"{t} {v:+.3f} s" for t, v in rep["clock_offsets"].items() if v != 0.0]
    parts = ["clock " + ", ".join(parts)] if parts else []
    for key in ("reordered", "dropped", "repaired", "removed"):
        items = [f"{k} {n}" for k, n in rep[key].items() if n]
        if items:
            parts.append(f"{key} " + ", ".join(items))
    if rep["virtual_imu"]:
        parts.append(f"virtual IMU messages {rep['virtual_imu']}")
    return "; ".join(parts)
