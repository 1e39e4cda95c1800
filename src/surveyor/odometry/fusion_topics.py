"""Which log topics the odometry fusion reads: the configured ones, checked, or the first of
each kind (wheel odometry, IMU, GPS; absolute poses only when configured)."""

from __future__ import annotations

from dataclasses import dataclass

from surveyor.core.errors import InputError
from surveyor.io.log_reader import TopicInfo
from surveyor.odometry.fusion_config import FusionConfig


@dataclass(frozen=True, slots=True)
class FusionTopics:
    odom: str | None  # Odometry or WheelState topic
    odom_kind: str | None  # "Odometry" or "WheelState"
    imu: str | None
    gps: str | None
    pose: str | None

    def used(self) -> list[str]:
        return [t for t in (self.odom, self.imu, self.gps, self.pose) if t is not None]


def detect_topics(topics: list[TopicInfo], cfg: FusionConfig, path: str = "") -> FusionTopics:
    """Pick the topics to use: the configured ones (checked), else the first of each kind."""
    kinds = {t.name: t.kind for t in topics}
    inp = cfg.input

    def pick(name: str | None, wanted: tuple[str, ...], what: str) -> str | None:
        if name is not None:
            if name not in kinds:
                raise InputError(path, f"{what} topic {name!r} not in the log ({_names(kinds)})")
            if kinds[name] not in wanted:
                raise InputError(
                    path, f"{what} topic {name!r} holds {kinds[name] or 'unsupported'} messages"
                )
            return name
        for kind in wanted:  # preference order: Odometry before raw wheel states
            for n, k in kinds.items():
                if k == kind:
                    return n
        return None

    odom = pick(inp.odom_topic, ("Odometry", "WheelState"), "odometry")
    if odom is None:
        raise InputError(path, f"no Odometry or WheelState topic ({_names(kinds)})")
    imu = pick(inp.imu_topic, ("Imu",), "IMU")
    gps = pick(inp.gps_topic, ("NavSatFix",), "GPS")
    pose = pick(inp.pose_topic, ("PoseStamped", "Odometry"), "pose") if inp.pose_topic else None
    return FusionTopics(odom, kinds[odom], imu, gps, pose)


def _names(kinds: dict[str, str]) -> str:
    return "topics: " + (", ".join(f"{n} [{k or '?'}]" for n, k in kinds.items()) or "none")
