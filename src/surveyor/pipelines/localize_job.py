"""The localization job (``surveyor localize MAP LOG``): a known map and a log in, the robot's
poses in that map out.

MAP is a ``map.yaml`` (AMCL) or a mapping run folder (``surveyor map`` output: ``map.yaml``,
``state.npz``, ``config.yaml``), which both methods take. The steps: read the map (and the saved
state for ``frozen``); open the log and pick its topics; run AMCL
(:mod:`surveyor.localization.amcl_stream`) or the frozen-map localizer
(:mod:`surveyor.localization.frozen_map`) over the stream; fuse the localization poses with the
wheel odometry in the global EKF behind its chi-squared gate (REP 105's map → odom filter,
:mod:`surveyor.odometry.fusion_run`); write ``trajectory.tum`` (base_link in the map frame, one
row per scan), ``fused.tum``, ``localization.png``, ``run.mcap`` and ``report.json``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from surveyor.core import se3
from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.core.messages import Message, Odometry, PoseStamped, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.io.map_files import OccupancyMap, read_map
from surveyor.io.state_file import read_arrays
from surveyor.localization.amcl import Amcl
from surveyor.localization.amcl_options import AmclOptions
from surveyor.localization.amcl_stream import AmclStream
from surveyor.localization.frozen_map import FrozenMapLocalizer, FrozenMapOptions
from surveyor.mapping.local_slam_stream import MapInputs
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_state import MapState
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_run import FusionResult, fuse_messages
from surveyor.odometry.fusion_topics import FusionTopics
from surveyor.pipelines.localize_products import odometry_trajectory, write_localization_products
from surveyor.pipelines.log_source import LogSource, time_window
from surveyor.pipelines.map_feed import feed, map_inputs, pick_scan_topic, pick_topics
from surveyor.pipelines.products import Products
from surveyor.pipelines.profiles import AUTO, ScanStampProperties, choose_map_profile, with_profile
from surveyor.sensors.stamp_quality import burst_fraction

Method = Literal["amcl", "frozen"]
Progress = Callable[[int, int, float], None]  # scans done, scans total, log seconds
LOCALIZATION_TOPIC = "/localization_pose"


@dataclass
class LocalizationInput:
    """What ``surveyor localize`` was asked."""

    map_path: Path
    log: Path
    method: Method = "amcl"
    initial_pose: F64 | None = None  # None with global_: particles over the free space
    global_: bool = False
    amcl: AmclOptions = field(default_factory=AmclOptions)
    frozen: FrozenMapOptions = field(default_factory=FrozenMapOptions)
    profile: str = AUTO
    start: float | None = None  # s after the log's first stamp: use the messages from here
    end: float | None = None  # ... up to here


@dataclass
class LocalizedMap:
    occupancy: OccupancyMap
    state: MapState | None  # the saved SLAM state (a mapping run folder)
    config: MapConfig  # the mapping run's configuration, or the defaults


@dataclass
class LocalizationResult:
    trajectory: Trajectory
    fused: Trajectory | None
    report: dict[str, Any]
    warnings: list[str] = field(default_factory=list)


def load_map(path: Path, method: Method) -> LocalizedMap:
    """The occupancy map (and saved state) at ``path``: a map.yaml or a mapping run folder."""
    folder = path if path.is_dir() else None
    yaml_path = path / "map.yaml" if folder is not None else path
    if not yaml_path.exists():
        raise InputError(str(path), "no map.yaml here: give a map.yaml or a `surveyor map` folder")
    occupancy = read_map(yaml_path)
    state = None
    config = MapConfig()
    if folder is not None and (folder / "state.npz").exists():
        state = MapState.from_arrays(read_arrays(folder / "state.npz"), str(folder / "state.npz"))
        config = MapConfig.model_validate(state.config)
    if method == "frozen" and state is None:
        raise InputError(
            str(path), "frozen-map localization needs a `surveyor map` folder with state.npz"
        )
    return LocalizedMap(occupancy, state, config)


def check_initial_pose(pose: F64, occupancy: OccupancyMap, source: str) -> None:
    """An InputError when the pose is not on a known, free cell of the map."""
    ox, oy, _ = occupancy.origin
    h, w = occupancy.grid.shape
    ix = int(np.floor((pose[0] - ox) / occupancy.resolution))
    iy = int(np.floor((pose[1] - oy) / occupancy.resolution))
    x1, y1 = ox + w * occupancy.resolution, oy + h * occupancy.resolution
    where = f"initial pose ({pose[0]:.2f}, {pose[1]:.2f})"
    if not (0 <= ix < w and 0 <= iy < h):
        raise InputError(
            source, f"{where} is outside the map ({ox:.1f}..{x1:.1f}, {oy:.1f}..{y1:.1f} m)"
        )
    p = occupancy.grid[iy, ix]
    if not np.isfinite(p):
        raise InputError(source, f"{where} is on an unknown cell of the map")
    if p > 0.65:
        raise InputError(source, f"{where} is on an occupied cell of the map")


def localize_log(
    request: LocalizationInput, out_dir: str | Path, progress: Progress | None = None
) -> LocalizationResult:
    """Localize the log's robot in the map and write the products into ``out_dir``."""
    wall0 = time.perf_counter()
    products = Products(out_dir)
    known = load_map(request.map_path, request.method)
    if request.initial_pose is not None:
        check_initial_pose(request.initial_pose, known.occupancy, str(request.map_path))
    if request.initial_pose is None and not request.global_:
        raise InputError(str(request.map_path), "give --initial-pose x,y,yaw or --global")
    with LogSource(request.log, echo=known.config.input.echo) as src:
        scan = pick_scan_topic(src, known.config)
        stamps = ScanStampProperties(scan, burst_fraction(src.stamps(scan)))
        choice = choose_map_profile(request.profile, stamps, known.config.input.burst_threshold)
        cfg = with_profile(known.config, choice)
        topics = pick_topics(src, cfg, scan)
        if topics.odometry is None:
            raise InputError(str(request.log), "no odometry topic: localization needs odometry")
        total = src.count(scan)
        runner = _make_runner(request, known, cfg, map_inputs(cfg, src, topics), progress, total)
        odometry: list[tuple[str, Message]] = []
        stream = _keep_odometry(
            time_window(src.stream(cfg.sensors, topics.streamed()), request.start, request.end),
            topics.odometry,
            odometry,
        )
        scans_read = feed(runner, stream, scan)  # type: ignore[arg-type]
        runner.drain()
        read_report = src.read_report
    poses, stamps_s, extra = _collect(runner)
    if len(stamps_s) == 0:
        raise InputError(str(request.log), f"no scans on {scan} could be localized")
    traj = Trajectory.from_se2(stamps_s, poses)
    kind = "WheelState" if topics.wheels else "Odometry"
    fused, warnings = _fuse(odometry, topics.odometry, kind, traj, str(request.log))
    wall = time.perf_counter() - wall0
    report = {
        "input": str(request.log),
        "map": str(request.map_path),
        "method": request.method,
        "initial_pose": None
        if request.initial_pose is None
        else list(map(float, request.initial_pose)),
        "global": request.global_,
        # The method's effective options, so a run can be repeated (`--set key=value`).
        "options": (request.amcl if request.method == "amcl" else request.frozen).model_dump(),
        "profile": choice.name,
        "profile_reasons": choice.reasons,
        "profile_keys": choice.changed,
        "scan_topic": scan,
        "odom_topic": topics.odometry,
        "scans_read": scans_read,
        "scans_localized": len(stamps_s),
        "messages_skipped": dict(read_report.skipped + runner.skipped),
        "problems": read_report.problems[:20],
        **extra,
        "fusion": _fusion_report(fused),
        "warnings": warnings,
        "log_seconds": float(stamps_s[-1] - stamps_s[0]) if len(stamps_s) > 1 else 0.0,
        "wall_seconds": wall,
    }
    report["real_time_factor"] = report["log_seconds"] / wall if wall > 0 else None
    odom_traj = odometry_trajectory(odometry)
    write_localization_products(products, known.occupancy, traj, fused, runner, odom_traj, report)
    return LocalizationResult(traj, fused.fused_global if fused else None, report, warnings)


def _make_runner(
    request: LocalizationInput,
    known: LocalizedMap,
    cfg: MapConfig,
    inputs: MapInputs,
    progress: Progress | None,
    total: int,
) -> AmclStream | FrozenMapLocalizer:
    scan_progress = None if progress is None else (lambda done, sec: progress(done, total, sec))
    if request.method == "frozen":
        assert known.state is not None
        initial = None if request.global_ else request.initial_pose
        return FrozenMapLocalizer(cfg, inputs, known.state, request.frozen, initial, scan_progress)
    amcl = Amcl(known.occupancy, request.amcl)
    if request.global_:
        amcl.set_global()
    else:
        assert request.initial_pose is not None
        amcl.set_pose(request.initial_pose)
    wait = cfg.input.odometry_wait_seconds
    return AmclStream(amcl, cfg.input.tracking_frame, inputs.wheels, wait)


def _keep_odometry(
    stream: Iterable[tuple[str, Message]], topic: str, kept: list[tuple[str, Message]]
) -> Iterable[tuple[str, Message]]:
    """The stream as it is, keeping the odometry messages for the fusion afterwards."""
    for item in stream:
        if item[0] == topic and isinstance(item[1], Odometry | WheelState):
            kept.append(item)
        yield item


def _collect(runner: AmclStream | FrozenMapLocalizer) -> tuple[F64, F64, dict[str, Any]]:
    if isinstance(runner, FrozenMapLocalizer):
        poses, ok = runner.poses()
        stamps = np.asarray(runner.scan_stamps)
        return poses[ok], stamps[ok], {"frozen": runner.stats()}
    t = runner.track
    ms = np.asarray(t.update_ms)
    extra = {
        "amcl": {
            "updates": len(ms),
            "update_ms_p50": float(np.percentile(ms, 50)) if len(ms) else None,
            "update_ms_p95": float(np.percentile(ms, 95)) if len(ms) else None,
            "particles": {
                "stamps": t.update_stamps,
                "counts": t.particle_counts,
                "fit_drop": t.fit_drop,
            },
            **runner.amcl_events(),
        }
    }
    return runner.poses(), np.asarray(t.stamps), extra


def _fuse(
    odometry: list[tuple[str, Message]], topic: str, kind: str, traj: Trajectory, log: str
) -> tuple[FusionResult | None, list[str]]:
    """The wheel odometry and the localization poses through the global EKF and its gate; a
    warning instead when the odometry gives the filter nothing to run on."""
    poses = traj.se2()
    located = [
        (
            LOCALIZATION_TOPIC,
            PoseStamped(float(t), "map", np.array([p[0], p[1], 0.0]), se3.yaw_to_quat(float(p[2]))),
        )
        for t, p in zip(traj.stamps, poses, strict=True)
    ]
    merged = sorted(odometry + located, key=lambda m: m[1].stamp)  # type: ignore[arg-type, return-value]
    topics = FusionTopics(odom=topic, odom_kind=kind, imu=None, gps=None, pose=LOCALIZATION_TOPIC)
    try:
        return fuse_messages(merged, topics, FusionConfig()), []
    except InputError as e:
        return None, [f"{log}: no fused trajectory: {e.what}"]


def _fusion_report(fused: FusionResult | None) -> dict[str, Any] | None:
    if fused is None:
        return None
    return {"gate": fused.gate.get("global"), "poses": len(fused.fused_global or [])}
