"""CARMEN text logs (plain or gzip'd, detected by magic bytes), streamed line by line.

Records and what they become (topic: message type):

- ``FLASER``/``RLASER``/``LASER3``/``LASER4`` (old format, ``num ranges... x y theta odom_x
  odom_y odom_theta ipc_timestamp host logger_timestamp``; the pose-less variant ``num
  ranges... ipc_timestamp host logger_timestamp`` is accepted too):
  ``/scan``, ``/rear_scan``, ``/scan3``, ``/scan4``: ``LaserScan`` (frames ``laser``,
  ``rear_laser``, ``laser3``, ``laser4``), plus ``/odom_laser`` (``/odom_rear_laser``...):
  ``Odometry`` odom → base_link with the odometry pose carried on the line, and
  ``/laser_pose`` (``/rear_laser_pose``...): ``PoseStamped`` with the line's ``x y theta`` (the
  laser pose; in ``*-corrected`` logs it is the SLAM-corrected pose, frame ``map``, otherwise
  frame ``odom``). Old lines carry no field of view: see ``_old_laser_geometry``.
- ``ROBOTLASER1..4``: the same three topics as the old lines of the same laser, with the
  geometry, max range and remissions (as intensities) given on the line.
- ``RAWLASER1..4``: ``/raw_scan``, ``/raw_rear_scan``, ``/raw_scan3``, ``/raw_scan4``.
- ``ODOM``: ``/odom``: ``Odometry`` odom → base_link, with ``tv``/``rv`` as velocities.
- ``TRUEPOS``: ``/truepos``: ``PoseStamped`` (frame ``map``) of the true pose.
- ``PARAM name value``: kept in ``reader.params`` (laser offsets, FOV, resolution, max range).
- ``/tf_static``: one static ``TransformStamped`` base_link → laser frame before the first scan
  of each laser, from the ``robot_*laser_offset`` PARAMs (CARMEN puts the rear laser behind
  the robot, facing backwards), else from the laser-vs-robot pose of the first ``ROBOTLASER``,
  else identity.
- Other record types (``NEFF``, ``SYNC``, ``SONAR``...) are ignored and counted in
  ``reader.ignored``; ``topics()`` lists them with an empty ``kind``.

Stamps: the record's ``ipc_timestamp`` (when the robot produced the data) by default,
``stamp="logger"`` for the logger's receive time. Messages come out in stamp order through a
reorder buffer of ``reorder_window`` seconds (CARMEN writes in arrival order, and odometry and
laser lines of one log can be a few hundred ms out of order). A stamp that lies more than the
window before the newest stamp seen (or 0 once the clock has started) cannot be placed in
time and is skipped (counted): the
``*-corrected`` logs follow every scan with an ``ODOM`` echo of the scan's pose stamped 0 or
with garbage such as ``1e-42``; that pose is the scan's ``/odom_laser`` pose anyway, and keeping
it would put two different odometry poses at one instant.

Some old logs print stamps with six significant digits (``1.13486e+09``: every record of
csail-corrected falls on one 10,000 s step), which leaves no order to sort by. Records whose stamp
is that coarse (resolution above ``_COARSE_S``) are stamped by record order instead,
``_RECORD_STEP_S`` apart, and the report notes it once.

Lines with the wrong number of tokens, non-numeric or non-finite values, or an unknown
lowercase/garbled record name are skipped and counted in ``report`` with file and line number;
a truncated gzip stream ends the pass with a note. Nothing raises mid-file.
"""

from __future__ import annotations

import gzip
import heapq
import io
import math
import zlib
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Literal

import numpy as np

from surveyor.core import se2, se3
from surveyor.core.errors import InputError
from surveyor.core.messages import LaserScan, Message, TransformStamped
from surveyor.io.carmen_format import (
    FRAME_LASER,
    LASERS,
    MAX_STAMP,
    OLD_LASER,
    RAW_LASER,
    RECORD_NAME,
    ROBOT_LASER,
    BadLine,
    Parsed,
    odometry_msg,
    parse_count,
    parse_floats,
    parse_ranges,
    pose_msg,
    record_topics,
    stamp_resolution,
)
from surveyor.io.log_reader import TopicInfo
from surveyor.io.read_report import ReadReport

# SICK LMS range codes from 81.83 m up are errors (dazzle, no return): no real return is that
# far, so anything at or beyond it is invalid unless a PARAM or the caller says otherwise.
SICK_ERROR_RANGE = 81.83


# A stamp token this coarse (s) cannot order records; they are stamped by record order instead.
_COARSE_S = 0.01
# A nominal record spacing: CARMEN logs hold a few laser and odometry records per 0.1-0.2 s.
_RECORD_STEP_S = 0.05


def _positive(token: str) -> bool:
    try:
        return float(token) > 0.0
    except ValueError:
        return False


def _open_text(path: Path) -> IO[str]:
    """Text stream of a plain or gzip'd file (by magic bytes, not by name)."""
    with path.open("rb") as f:
        magic = f.read(2)
    if magic == b"\x1f\x8b":
        return io.TextIOWrapper(gzip.open(path, "rb"), encoding="latin-1", newline=None)
    # latin-1 maps every byte, so odd bytes become garbage tokens instead of decode errors.
    return path.open("r", encoding="latin-1", newline=None)


class CarmenReader:
    """``LogReader`` for CARMEN logs; see the module docstring for topics and conventions.

    Options: ``stamp`` ("ipc" | "logger"), ``max_range`` (m, overrides PARAMs and the SICK
    default for every laser), ``fov`` (rad, overrides the assumed field of view of old laser
    lines), ``corrected`` (frame of ``/laser_pose``: ``map`` if True, ``odom`` if False; by
    default True when the file name contains "corrected"), ``reorder_window`` (s).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        stamp: Literal["ipc", "logger"] = "ipc",
        max_range: float | None = None,
        fov: float | None = None,
        corrected: bool | None = None,
        reorder_window: float = 1.0,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(str(self.path), "no such file")
        if stamp not in ("ipc", "logger"):
            raise ValueError(f"stamp must be 'ipc' or 'logger', got {stamp!r}")
        self.stamp_source = stamp
        self.max_range = max_range
        self.fov = fov
        self.corrected = "corrected" in self.path.name.lower() if corrected is None else corrected
        self.reorder_window = float(reorder_window)
        self.report = ReadReport(str(self.path))
        self.params: dict[str, str] = {}
        self.ignored: Counter[str] = Counter()
        self._clock = -math.inf
        self._tf_sent: set[int] = set()
        self._record_counts: Counter[str] | None = None
        self._stamped = False  # some record carries a stamp above 0 (set by _count_records)
        self._streams: list[IO[str]] = []

    # -- LogReader protocol -------------------------------------------------------------------

    def topics(self) -> list[TopicInfo]:
        """Topics from a cheap first pass counting record names (bad lines still counted)."""
        return record_topics(self._count_records())

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[str, Message]]:
        """``(topic, message)`` in stamp order; a new pass (and a fresh ``report``) per call.

        Run one pass at a time: the reorder clock and PARAMs belong to the reader.
        """
        self.report.clear()  # in place: callers hold on to ``reader.report``
        self.ignored = Counter()
        self.params = {}  # PARAMs apply from where they appear in the log
        want = None if topics is None else set(topics)
        heap: list[tuple[float, int, str, Message]] = []
        for seq, (topic, msg) in enumerate(self._records(want)):
            heapq.heappush(heap, (msg.stamp, seq, topic, msg))
            horizon = self._clock - self.reorder_window
            while heap and heap[0][0] <= horizon:
                _, _, t, m = heapq.heappop(heap)
                self.report.count(t)
                yield t, m
        while heap:
            _, _, t, m = heapq.heappop(heap)
            self.report.count(t)
            yield t, m

    def close(self) -> None:
        for s in self._streams:
            s.close()
        self._streams.clear()

    def __enter__(self) -> CarmenReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals ------------------------------------------------------------------------------

    def _lines(self) -> Iterator[tuple[int, str]]:
        try:
            stream = _open_text(self.path)
        except OSError as e:
            raise InputError(str(self.path), f"cannot open: {e}") from e
        self._streams.append(stream)
        n = 0
        try:
            for n, line in enumerate(stream, start=1):
                yield n, line
        except (EOFError, OSError, zlib.error) as e:
            self.report.skip("truncated or corrupt file", f"line {n + 1}", str(e))
        finally:
            stream.close()
            if stream in self._streams:
                self._streams.remove(stream)

    def _count_records(self) -> Counter[str]:
        if self._record_counts is None:
            counts: Counter[str] = Counter()
            saved = self.report
            self.report = ReadReport(str(self.path))  # the counting pass reports nothing
            for _, line in self._lines():
                head = line.split(None, 1)
                if head and RECORD_NAME.match(head[0]):
                    counts[head[0]] += 1
                    tok = line.split()
                    if head[0] == "PARAM":
                        if len(tok) >= 3:
                            self.params.setdefault(tok[1], tok[2])
                    elif not self._stamped and len(tok) >= 4:
                        self._stamped = _positive(
                            tok[-3] if self.stamp_source == "ipc" else tok[-1]
                        )
            self.report = saved
            self._record_counts = counts
        return self._record_counts

    def _records(self, want: set[str] | None) -> Iterator[tuple[str, Message]]:
        """Messages in file order, minus lines whose stamp cannot be placed in time.

        Maintains ``self._clock`` (the newest stamp so far) for the reorder buffer.
        """
        self._clock = -math.inf
        self._tf_sent = set()
        synthetic = -math.inf  # the last record-order stamp given, when stamps are coarse
        self._count_records()
        noted = False
        if not self._stamped:
            # Every stamp is 0 (some public logs were written so): file order is the only
            # time there is, so every record is stamped by it.
            noted = True
            self.report.note(
                f"every record is stamped 0 s: records are stamped by file order instead, "
                f"{_RECORD_STEP_S} s apart"
            )
        for n, line in self._lines():
            tok = line.split()
            if not tok or tok[0].startswith("#"):
                continue
            rec = tok[0]
            try:
                out = self._parse(rec, tok)
            except BadLine as e:
                self.report.skip(e.reason, f"line {n}", e.detail)
                continue
            if out is None:
                continue
            stamp, msgs = out
            token = tok[-3] if self.stamp_source == "ipc" else tok[-1]  # as _stamp reads it
            if not self._stamped:
                synthetic = max(0.0, synthetic + _RECORD_STEP_S)
                stamp = synthetic
                for _, msg in msgs:
                    msg.stamp = stamp
            elif stamp > 0.0 and (step := stamp_resolution(token)) > _COARSE_S:
                if not noted:
                    noted = True
                    self.report.note(
                        f"line {n}: stamps resolve only {step:g} s ({token!r}): records are "
                        f"stamped by file order instead, {_RECORD_STEP_S} s apart"
                    )
                # From the first coarse stamp on, file order alone: the coarse value's own
                # steps (10⁴ s) would open gaps that never happened.
                synthetic = stamp if synthetic == -math.inf else synthetic + _RECORD_STEP_S
                stamp = synthetic
                for _, msg in msgs:
                    msg.stamp = stamp
            if stamp < self._clock - self.reorder_window or stamp <= 0.0 < self._clock:
                self.report.skip(
                    "stamp out of time order",
                    f"line {n}",
                    f"{rec} at {stamp:.6g} s, log clock {self._clock:.6f} s",
                )
                continue
            self._clock = max(self._clock, stamp)
            for topic, msg in msgs:
                if isinstance(msg, TransformStamped):
                    self._tf_sent.add(FRAME_LASER[msg.child])
                if want is None or topic in want:
                    yield topic, msg

    def _stamp(self, tok: list[str], what: str) -> float:
        """ipc or logger stamp from the ``ipc_timestamp host logger_timestamp`` tail."""
        ipc, logger = parse_floats([tok[-3], tok[-1]], f"{what} timestamp")
        stamp = ipc if self.stamp_source == "ipc" else logger
        if not -MAX_STAMP < stamp < MAX_STAMP:
            # 1e20 s is a damaged field: at that size a float cannot tell instants 0.01 s
            # apart, and the sensors layer's 100 Hz grid would crawl across the gap
            raise BadLine(f"{what} timestamp out of range", f"{stamp:.6g} s")
        return stamp

    def _parse(self, rec: str, tok: list[str]) -> Parsed | None:
        if rec == "ODOM":
            if len(tok) != 10:
                raise BadLine("ODOM with a wrong token count", f"{len(tok)}, expected 10")
            v = parse_floats(tok[1:7], "ODOM")
            stamp = self._stamp(tok, "ODOM")
            return stamp, [("/odom", odometry_msg(stamp, v[:3], v[3], v[4]))]
        if rec in OLD_LASER:
            return self._old_laser(rec, OLD_LASER[rec], tok)
        if rec in ROBOT_LASER:
            return self._new_laser(rec, ROBOT_LASER[rec], tok, robot=True)
        if rec in RAW_LASER:
            return self._new_laser(rec, RAW_LASER[rec], tok, robot=False)
        if rec == "TRUEPOS":
            if len(tok) != 10:
                raise BadLine("TRUEPOS with a wrong token count", f"{len(tok)}, expected 10")
            v = parse_floats(tok[1:7], "TRUEPOS")
            stamp = self._stamp(tok, "TRUEPOS")
            return stamp, [("/truepos", pose_msg(stamp, "map", v[:3]))]
        if rec == "PARAM":
            if len(tok) < 3:
                raise BadLine("PARAM without name and value")
            self.params[tok[1]] = tok[2]
            return None
        if not RECORD_NAME.match(rec):
            raise BadLine("unknown record", repr(rec[:20]))
        self.ignored[rec] += 1
        return None

    # -- lasers ---------------------------------------------------------------------------------

    def _param(self, name: str) -> float | None:
        try:
            v = float(self.params[name])
        except (KeyError, ValueError):
            return None
        return v if math.isfinite(v) else None

    def _range_max(self, k: int, on_line: float | None = None) -> float:
        if self.max_range is not None:
            return float(self.max_range)
        if on_line is not None and on_line > 0:
            return on_line
        p = self._param(f"robot_{LASERS[k].robot_param}_laser_max")
        return min(p, SICK_ERROR_RANGE) if p is not None and p > 0 else SICK_ERROR_RANGE

    def _old_laser_geometry(self, k: int, n: int) -> tuple[float, float]:
        """``(angle_min, angle_increment)`` of an old laser line with ``n`` beams.

        The field of view is ``fov`` (option), else PARAM ``laser_<name>_fov`` (radians, or
        degrees when above 2*pi), else 180°; beams are spread evenly over it, first beam at
        -fov/2 (the convention the benchmark bags of the same logs use). A PARAM
        ``laser_<name>_resolution`` (degrees) only overrides the 180° guess when (n-1) beams
        at that resolution cover a clearly different angle (more than one beam off).
        """
        if n < 2:
            return 0.0, 0.0
        fov = self.fov
        if fov is None:
            pf = self._param(f"laser_{LASERS[k].param}_fov")
            if pf is not None and pf > 0:
                fov = math.radians(pf) if pf > 2 * math.pi + 1e-6 else pf
        if fov is None:
            fov = math.pi
            res = self._param(f"laser_{LASERS[k].param}_resolution")
            if res is not None and res > 0:
                r = math.radians(res)
                if abs((n - 1) * r - math.pi) > r * 1.0001:
                    fov = (n - 1) * r
        return -fov / 2.0, fov / (n - 1)

    def _old_laser(self, rec: str, k: int, tok: list[str]) -> Parsed:
        n = parse_count(tok, 1, rec)
        if len(tok) == n + 11:
            tail = parse_floats(tok[n + 2 : n + 8], rec)
        elif len(tok) == n + 5:
            tail = None
        else:
            raise BadLine(
                f"{rec} with a wrong token count", f"{len(tok)}, expected {n + 11} for {n} beams"
            )
        stamp = self._stamp(tok, rec)
        lz = LASERS[k]
        ranges = parse_ranges(tok[2 : 2 + n], rec)
        a0, inc = self._old_laser_geometry(k, n)
        out: list[tuple[str, Message]] = []
        self._maybe_tf(k, stamp, None, out)
        out.append((lz.scan, LaserScan(stamp, lz.frame, a0, inc, ranges, 0.0, self._range_max(k))))
        if tail is not None:
            out.append((lz.odom, odometry_msg(stamp, tail[3:6])))
            out.append((lz.pose, pose_msg(stamp, "map" if self.corrected else "odom", tail[0:3])))
        return stamp, out

    def _new_laser(self, rec: str, k: int, tok: list[str], robot: bool) -> Parsed:
        # RAWLASERn type start fov res max_range accuracy remission_mode n [r] m [rem] ts h ts
        # ROBOTLASERn adds laser_pose(3) robot_pose(3) tv rv fwd_safety side_safety turn_axis.
        n = parse_count(tok, 8, rec)
        m = parse_count(tok, 9 + n, rec)
        extra = 11 if robot else 0
        expected = 13 + n + m + extra
        if len(tok) != expected:
            raise BadLine(f"{rec} with a wrong token count", f"{len(tok)}, expected {expected}")
        head = parse_floats(tok[2:7], rec)
        start, _fov, res, max_range = head[0], head[1], head[2], head[3]
        ranges = parse_ranges(tok[9 : 9 + n], rec)
        rem = parse_ranges(tok[10 + n : 10 + n + m], rec) if m == n and m > 0 else None
        stamp = self._stamp(tok, rec)
        lz = LASERS[k]
        scan = LaserScan(
            stamp, lz.frame, start, res, ranges, 0.0, self._range_max(k, max_range), rem
        )
        out: list[tuple[str, Message]] = []
        if not robot:
            self._maybe_tf(k, stamp, None, out)
            out.append((lz.raw, scan))
            return stamp, out
        p = parse_floats(tok[10 + n + m : 10 + n + m + 8], rec)
        laser_pose, robot_pose = p[0:3], p[3:6]
        self._maybe_tf(k, stamp, se2.between(robot_pose, laser_pose), out)
        out.append((lz.scan, scan))
        out.append((lz.odom, odometry_msg(stamp, robot_pose, p[6], p[7])))
        out.append((lz.pose, pose_msg(stamp, "map" if self.corrected else "odom", laser_pose)))
        return stamp, out

    def _maybe_tf(
        self, k: int, stamp: float, measured: np.ndarray | None, out: list[tuple[str, Message]]
    ) -> None:
        if k in self._tf_sent:  # marked sent by _records once the line is accepted
            return
        name = LASERS[k].robot_param
        off = self._param(f"robot_{name}laser_offset")
        side = self._param(f"robot_{name}laser_side_offset") or 0.0
        ang = self._param(f"robot_{name}laser_angular_offset") or 0.0
        if off is not None:
            # CARMEN measures the rear laser's offset backwards and mounts it facing back.
            pose = [-off, -side, math.pi + ang] if k == 2 else [off, side, ang]
        elif measured is not None:
            pose = [float(v) for v in measured]
        else:
            pose = [0.0, 0.0, 0.0]
        out.append(
            (
                "/tf_static",
                TransformStamped(
                    stamp,
                    "base_link",
                    LASERS[k].frame,
                    np.array([pose[0], pose[1], 0.0]),
                    se3.yaw_to_quat(pose[2]),
                    static=True,
                ),
            )
        )
