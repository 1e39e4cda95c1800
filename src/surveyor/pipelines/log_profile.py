"""What a mapping run measures of a log before mapping it, and the profile that chooses: scan
stamp bursts, how far apart the scans are by odometry, how much of each scan returns
(:mod:`surveyor.pipelines.profiles`)."""

from __future__ import annotations

from typing import Any

from surveyor.mapping.map_config import MapConfig
from surveyor.pipelines.log_source import LogSource
from surveyor.pipelines.map_feed import MapTopics, pick_scan_topic, pick_topics
from surveyor.pipelines.profiles import (
    ProfileChoice,
    ScanStampProperties,
    SparseThresholds,
    choose_map_profile,
    with_profile,
)
from surveyor.sensors.scan_returns import median_return_share
from surveyor.sensors.scan_spacing import ScanSpacing, scan_spacing
from surveyor.sensors.stamp_quality import burst_fraction


def measure_spacing(src: LogSource, cfg: MapConfig, scan_stamps: list[float]) -> ScanSpacing | None:
    """How far apart the scans are by the odometry topic (None without one)."""
    odom = src.pick("Odometry", cfg.input.odom_topic) if cfg.input.use_odometry else None
    if odom is None:
        return None
    return scan_spacing(scan_stamps, *src.odometry_poses(odom))


def choose_inputs(
    src: LogSource, cfg: MapConfig, profile: str
) -> tuple[Any, ScanStampProperties, ProfileChoice, MapConfig, MapTopics]:
    """The scan topic's stamps and their properties, the profile they choose, the configuration
    with that profile, and the topics to map from (picked after the profile: it may drop some)."""
    scan = pick_scan_topic(src, cfg)
    scan_stamps, shares = src.scan_stamps_and_returns(scan)
    stamps = ScanStampProperties(
        scan,
        burst_fraction(scan_stamps),
        measure_spacing(src, cfg, scan_stamps),
        median_return_share(shares),
    )
    c = cfg.input
    sparse = SparseThresholds(
        c.sparse_step_threshold, c.sparse_turn_threshold, c.few_returns_threshold
    )
    choice = choose_map_profile(profile, stamps, cfg.input.burst_threshold, sparse)
    cfg = with_profile(cfg, choice)
    return scan_stamps, stamps, choice, cfg, pick_topics(src, cfg, scan)
