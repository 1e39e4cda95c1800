"""The odometry job (``surveyor odometry``): a log in, wheel-only, IMU-aided and fused
trajectories, a GPS comparison and a report out.

The steps: open the log and pick its topics (:class:`~surveyor.pipelines.log_source.LogSource`,
:func:`~surveyor.odometry.fusion_topics.detect_topics`); feed its messages, as recorded, through
:func:`~surveyor.odometry.fusion_run.fuse_messages`; with ``gps``, compare every estimate with
the log's GPS track (seed 002 §3.3: ENU about the first good fix, SE(2)-aligned); write the
products (:mod:`surveyor.pipelines.products`): ``wheel.tum``, ``imu_aided.tum`` (with an IMU),
``fused.tum`` (odom frame, no GPS), ``fused_gps.tum`` / ``fused_global.tum`` (the global filter,
map = ENU frame, when it ran), ``config.yaml``, ``odometry.png`` (with ``gps``) and
``report.json`` last.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core.errors import InputError
from surveyor.core.trajectory import Trajectory
from surveyor.eval.gps_comparison import GpsComparison, compare_estimates
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_run import FusionResult, Progress, fuse_messages
from surveyor.odometry.fusion_topics import detect_topics
from surveyor.pipelines.log_source import LogSource
from surveyor.pipelines.products import Products

NOT_INDEPENDENT = "GPS was an input of this estimate: not an independent check"


@dataclass
class OdometryRun:
    result: FusionResult
    comparisons: dict[str, GpsComparison]  # estimate name → its comparison with the GPS
    report: dict[str, Any]  # as written to report.json
    products: Products


def fuse_log(
    path: str | Path,
    cfg: FusionConfig | None = None,
    progress: Progress | None = None,
    require_gps: bool = False,
) -> FusionResult:
    """Open ``path`` (any log :func:`~surveyor.io.log_reader.open_log` reads), pick topics,
    fuse (see :mod:`surveyor.odometry.fusion_run`).

    ``require_gps`` (or ``fuse.gps``) makes a log without a NavSatFix topic an error up front.
    """
    cfg = cfg or FusionConfig()
    t0 = time.perf_counter()
    with LogSource(path) as src:
        topics = detect_topics(src.infos, cfg, str(path))
        if (require_gps or cfg.fuse.gps) and topics.gps is None:
            raise InputError(
                str(path), f"no NavSatFix topic to compare with or fuse ({src.topic_list})"
            )
        expected = sum(max(src.count(t), 0) for t in topics.used())
        stream = src.reader.messages(topics.used())
        try:
            result = fuse_messages(stream, topics, cfg, progress, expected)
        except InputError as e:
            raise InputError(str(path), e.what) from None
        rep = src.read_report
        result.info["messages_read"] = dict(rep.read)
        skipped = Counter(rep.skipped)
        skipped.update(result.skipped)
        result.skipped = dict(skipped)
        result.problems = list(rep.problems)
    result.info["wall_seconds"] = time.perf_counter() - t0
    result.info["real_time_factor"] = result.info["log_seconds"] / max(
        result.info["wall_seconds"], 1e-9
    )
    return result


def run_odometry(
    log: str | Path,
    out_dir: str | Path,
    cfg: FusionConfig | None = None,
    gps: bool = False,
    progress: Progress | None = None,
) -> OdometryRun:
    """Fuse ``log`` and write the products into ``out_dir`` (see the module doc)."""
    cfg = cfg or FusionConfig()
    log = Path(log)
    t0 = time.perf_counter()
    result = fuse_log(log, cfg, progress, require_gps=gps)
    comparisons = compare_with_gps(result, cfg) if gps else {}
    products = Products(out_dir)
    write_trajectories(products, result, cfg, f"surveyor odometry {log.name}")
    products.config(cfg)
    report = result.report()
    report["input"] = str(log)
    report["topics_used"] = result.topics.used()
    if gps:
        report["gps_error"] = gps_report(result, cfg, comparisons)
        if comparisons:
            plot(products.path("odometry.png"), result, cfg, comparisons)
            products.record("odometry.png")
    report["wall_seconds_total"] = time.perf_counter() - t0
    products.report(_jsonable(report), newline=True)
    return OdometryRun(result, comparisons, report, products)


def global_name(result: FusionResult, cfg: FusionConfig) -> str:
    """The global filter's estimate: ``fused_with_gps`` when it fused the GPS."""
    return "fused_with_gps" if cfg.fuse.gps and result.topics.gps else "fused_global"


def estimates(result: FusionResult, cfg: FusionConfig) -> dict[str, Trajectory]:
    """The trajectories to compare with the GPS, by name."""
    out = {"wheel": result.wheel}
    if result.imu_aided is not None:
        out["imu_aided"] = result.imu_aided
    out["fused"] = result.fused
    if result.fused_global is not None and len(result.fused_global):
        out[global_name(result, cfg)] = result.fused_global
    return out


def compare_with_gps(result: FusionResult, cfg: FusionConfig) -> dict[str, GpsComparison]:
    """Every estimate against the log's GPS track (the fused-with-GPS one unaligned)."""
    assert result.gps is not None
    c = cfg.compare
    return compare_estimates(
        estimates(result, cfg),
        result.gps,
        c.alignment,
        c.transform,
        c.max_time_gap,
        in_enu=frozenset({"fused_with_gps"}),
    )


def write_trajectories(
    products: Products, result: FusionResult, cfg: FusionConfig, src: str
) -> None:
    """The TUM files, each with a header naming ``src`` and what it holds."""
    imu = result.topics.imu is not None and cfg.fuse.imu_yaw_rate
    products.trajectory(result.wheel, "wheel.tum", header=f"{src}: wheel odometry, odom")
    if result.imu_aided is not None:
        products.trajectory(
            result.imu_aided, "imu_aided.tum", header=f"{src}: wheel speed + IMU yaw"
        )
    products.trajectory(
        result.fused,
        "fused.tum",
        header=f"{src}: {result.filter_kind}, wheel{' + IMU' if imu else ''} (no GPS), odom",
    )
    if result.fused_global is not None:
        name = "fused_gps" if global_name(result, cfg) == "fused_with_gps" else "fused_global"
        products.trajectory(
            result.fused_global,
            f"{name}.tum",
            header=f"{src}: {result.filter_kind} global filter (GPS/pose fused), map=ENU",
        )


def gps_report(
    result: FusionResult, cfg: FusionConfig, comparisons: dict[str, GpsComparison]
) -> dict[str, Any]:
    """The report's ``gps_error`` section."""
    assert result.gps is not None
    rep: dict[str, Any] = {
        "origin_lat_lon_alt": list(result.gps.origin) if result.gps.origin else None,
        "fixes_used": result.gps.used,
        "fixes_dropped": result.gps.dropped,
        "alignment": cfg.compare.alignment,
    }
    for name, c in comparisons.items():
        entry: dict[str, Any] = dict(c.summary())
        entry["fixes_unmatched"] = c.fixes_unmatched
        entry["alignment"] = c.alignment
        entry["transform_xy_yaw"] = [float(v) for v in c.transform]
        if name == "fused_with_gps":
            entry["note"] = NOT_INDEPENDENT
        rep[name] = entry
    return rep


def plot(
    out: Path, result: FusionResult, cfg: FusionConfig, comparisons: dict[str, GpsComparison]
) -> Path:
    """``odometry.png``: the aligned paths over the GPS fixes, and their errors over time."""
    from surveyor.viz.odometry_plot import PlotSeries, plot_odometry

    assert result.gps is not None
    est = estimates(result, cfg)
    series = {
        name: PlotSeries(
            path_xy=c.align(est[name].se2())[:, :2],
            error_stamps=c.stamps,
            errors=c.errors,
            summary=f"mean {c.summary()['mean_m']:.2f} m",
        )
        for name, c in comparisons.items()
    }
    title = f"{result.topics.odom} + {result.topics.imu or 'no IMU'} vs {result.topics.gps}"
    return plot_odometry(out, result.gps.enu[:, :2], series, title, t0=result.gps.stamps[0])


def _jsonable(x: Any) -> Any:
    """String keys, plain numbers, None for non-finite floats."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x
