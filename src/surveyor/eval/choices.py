"""The enumerated options of the metrics, in a module without numpy so that the CLI can name
them in its options without importing the metrics."""

from __future__ import annotations

from enum import StrEnum


class Alignment(StrEnum):
    NONE = "none"
    SE2 = "se2"
    SE3 = "se3"
    SIM3 = "sim3"


class DeltaUnit(StrEnum):
    FRAMES = "frames"
    METERS = "m"
