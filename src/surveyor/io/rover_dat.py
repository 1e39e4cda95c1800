"""BreezySLAM's ``.dat`` rover logs (``examples/exp1.dat``): one line per Hokuyo scan.

Line layout (as BreezySLAM's ``log2pgm.py`` reads it): token 0 the timestamp in µs, tokens 2
and 3 the left and right wheel encoder ticks, tokens 24..705 the 682 URG-04LX ranges in mm.
BreezySLAM drops the last token of each line, and so do we (the lines hold 707 tokens).

Messages: ``/wheels`` ``WheelState`` (ticks; the robot: 2000 ticks/rev, wheel radius 0.077 m,
half axle 0.165 m, see ``ROVER_WHEELS``) and ``/scan`` ``LaserScan`` in frame ``laser``. The
scan geometry is the URG-04LX's own: steps 44..725 of 1024 per turn, step 384 straight
ahead, counter-clockwise, so beam ``i`` is at ``(i - 340) * 360/1024`` degrees. Ranges below
20 mm are the sensor's error codes (invalid, ``range_min``). A static base_link → laser
transform is sent first with ``laser_offset`` metres forward (BreezySLAM's example uses
0.145 m for this rover).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from surveyor.core.errors import InputError
from surveyor.core.messages import LaserScan, Message, TransformStamped, WheelState
from surveyor.io.log_reader import TopicInfo
from surveyor.io.read_report import ReadReport

ROVER_WHEELS = {"ticks_per_rev": 2000, "wheel_radius": 0.077, "half_axle": 0.165}
_BEAMS = 682
_FIRST_RANGE = 24
_STEP = 2 * math.pi / 1024


class RoverDatReader:
    """``LogReader`` for BreezySLAM rover ``.dat`` logs."""

    def __init__(self, path: str | Path, *, laser_offset: float = 0.145) -> None:
        self.path = Path(path)
        self.wheel_geometry = dict(ROVER_WHEELS)  # a sensor fact consumers may use
        if not self.path.is_file():
            raise InputError(str(self.path), "no such file")
        self.laser_offset = laser_offset
        self.report = ReadReport(str(self.path))
        self._lines: int | None = None

    def topics(self) -> list[TopicInfo]:
        if self._lines is None:
            with self.path.open("rb") as f:
                self._lines = sum(1 for line in f if line.strip())
        n = self._lines
        return [
            TopicInfo("/scan", "rover_dat", n, "LaserScan"),
            TopicInfo("/wheels", "rover_dat", n, "WheelState"),
            TopicInfo("/tf_static", "rover_dat", 1, "TransformStamped"),
        ]

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[str, Message]]:
        self.report.clear()  # in place: callers hold on to ``reader.report``
        want = None if topics is None else set(topics)
        last = -math.inf
        sent_tf = False
        with self.path.open("r", encoding="latin-1") as f:
            for n, line in enumerate(f, start=1):
                tok = line.split()
                if not tok:
                    continue
                if len(tok) < _FIRST_RANGE + _BEAMS + 1:
                    self.report.skip("rover line too short", f"line {n}", f"{len(tok)} tokens")
                    continue
                try:
                    stamp = int(tok[0]) * 1e-6
                    left, right = int(tok[2]), int(tok[3])
                    mm = np.array(tok[_FIRST_RANGE : _FIRST_RANGE + _BEAMS], dtype=np.float32)
                except ValueError:
                    self.report.skip("rover line that is not numeric", f"line {n}")
                    continue
                if not 0 <= stamp < 2**32:  # beyond ROS time's range: a damaged field
                    self.report.skip("rover line with a time stamp out of range", f"line {n}")
                    continue
                if stamp < last:
                    self.report.skip("rover line out of time order", f"line {n}")
                    continue
                last = stamp
                out: list[tuple[str, Message]] = []
                if not sent_tf:
                    sent_tf = True
                    tf = TransformStamped(
                        stamp, "base_link", "laser", np.array([self.laser_offset, 0.0, 0.0]),
                        np.array([0.0, 0.0, 0.0, 1.0]), static=True,
                    )  # fmt: skip
                    out.append(("/tf_static", tf))
                out.append(("/wheels", WheelState(stamp, left_ticks=left, right_ticks=right)))
                scan = LaserScan(
                    stamp, "laser", -340 * _STEP, _STEP, mm / 1000.0, range_min=0.02,
                    range_max=5.6, scan_time=0.1,
                )  # fmt: skip
                out.append(("/scan", scan))
                for topic, msg in out:
                    if want is None or topic in want:
                        self.report.count(topic)
                        yield topic, msg

    def close(self) -> None:
        pass

    def __enter__(self) -> RoverDatReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
