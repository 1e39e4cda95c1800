"""Collect a pose topic (Odometry or PoseStamped) of a log into a trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from surveyor.core.errors import InputError
from surveyor.core.messages import Odometry, PoseStamped
from surveyor.core.trajectory import Trajectory
from surveyor.io.log_reader import open_log, topic_list

POSE_KINDS = ("Odometry", "PoseStamped")


def trajectory_from_topic(path: str | Path, topic: str | None = None) -> Trajectory:
    """The poses of ``topic`` (default: the first odometry topic) by header stamp."""
    with open_log(path) as log:
        kinds = {t.name: t.kind for t in log.topics()}
        if topic is None:
            topic = next((n for n, k in kinds.items() if k == "Odometry"), None) or next(
                (n for n, k in kinds.items() if k == "PoseStamped"), None
            )
            if topic is None:
                there = topic_list(log.topics())
                raise InputError(str(path), f"no Odometry or PoseStamped topic ({there})")
        elif kinds.get(topic) not in POSE_KINDS:
            there = topic_list(log.topics())
            raise InputError(
                str(path), f"topic {topic!r} is not an Odometry/PoseStamped topic ({there})"
            )
        stamps, pos, quat = [], [], []
        for _, msg in log.messages([topic]):
            if isinstance(msg, Odometry | PoseStamped):
                stamps.append(msg.stamp)
                pos.append(msg.position)
                quat.append(msg.orientation)
    if not stamps:
        raise InputError(str(path), f"topic {topic!r} holds no messages")
    return Trajectory(np.asarray(stamps), np.asarray(pos), np.asarray(quat)).sorted()
