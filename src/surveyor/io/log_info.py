"""What is in a log and what is wrong with it: ``inspect_log(path) -> LogInfo``.

One streaming pass over the messages of any log ``open_log`` reads, in constant memory per
topic. Stamp checks look at header stamps in log order, per topic (per child frame for TF, where
several publishers interleave legitimately):

* out of order: a stamp earlier than the previous one of the same stream;
* duplicated: a stamp equal to the previous one;
* gap: a period longer than 5x the stream's median period. The median comes from a histogram
  of periods with 64 logarithmic bins per decade, so it and the gap threshold are exact to
  within ~4 %; the largest gap is exact;
* clock mismatch: a topic whose first stamp is more than 1 s away from the (lower) median first
  stamp of all topics: usually a sensor stamped by another clock (e.g. sim vs. wall time).

Static transforms and zero stamps (unset headers) stay out of the time spans and clock checks;
zero stamps are counted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core.messages import Imu, LaserScan, TransformStamped
from surveyor.io.log_reader import open_log

GAP_FACTOR = 5.0
CLOCK_TOLERANCE_S = 1.0
MAX_FRAME_IDS = 32  # keep memory bounded if a log invents frames (e.g. one per object)
_BINS_PER_DECADE = 64
_MIN_PERIOD_EXP = -9  # histogram covers 1 ns ..
_MAX_PERIOD_EXP = 6  # .. 1e6 s (longer periods land in the last bin)
_N_BINS = (_MAX_PERIOD_EXP - _MIN_PERIOD_EXP) * _BINS_PER_DECADE


def _bin_of(period: float) -> int:
    b = int((math.log10(period) - _MIN_PERIOD_EXP) * _BINS_PER_DECADE)
    return min(max(b, 0), _N_BINS - 1)


def _bin_centre(b: int) -> float:
    return 10.0 ** (_MIN_PERIOD_EXP + (b + 0.5) / _BINS_PER_DECADE)


def _bin_lower(b: int) -> float:
    return 10.0 ** (_MIN_PERIOD_EXP + b / _BINS_PER_DECADE)


class _Stream:
    """Stamp checks of one sequence of header stamps."""

    __slots__ = ("last", "out_of_order", "duplicates", "hist", "max_period")

    def __init__(self) -> None:
        self.last: float | None = None
        self.out_of_order = 0
        self.duplicates = 0
        self.hist: dict[int, int] = {}  # sparse: real logs fill a handful of bins
        self.max_period = 0.0

    def add(self, t: float) -> None:
        last = self.last
        self.last = t
        if last is None:
            return
        d = t - last
        if d > 0.0:
            b = _bin_of(d)
            self.hist[b] = self.hist.get(b, 0) + 1
            if d > self.max_period:
                self.max_period = d
        elif d == 0.0:
            self.duplicates += 1
        else:
            self.out_of_order += 1


def _median_bin(hist: dict[int, int]) -> int | None:
    total = sum(hist.values())
    if not total:
        return None
    acc = 0
    for b in sorted(hist):
        acc += hist[b]
        if 2 * acc >= total:
            return b
    return None  # unreachable


def _gaps(hist: dict[int, int]) -> tuple[float | None, int]:
    """Median period and the number of periods above ``GAP_FACTOR`` times it."""
    mb = _median_bin(hist)
    if mb is None:
        return None, 0
    median = _bin_centre(mb)
    threshold = GAP_FACTOR * median
    return median, sum(n for b, n in hist.items() if _bin_lower(b) >= threshold)


@dataclass
class TopicStats:
    name: str
    msgtype: str
    kind: str  # surveyor message class, "" when unsupported (then only the index count is known)
    count: int  # log records: read, or the index count for unsupported topics
    transforms: int = 0  # TF topics: TransformStamped inside those records
    static: bool = False  # static transforms (/tf_static)
    rate_hz: float | None = None
    first_stamp: float | None = None  # min / max header stamp (zero stamps excluded)
    last_stamp: float | None = None
    span_s: float | None = None
    frame_ids: list[str] = field(default_factory=list)  # TF: "parent->child"
    out_of_order: int = 0
    duplicate_stamps: int = 0
    median_period_s: float | None = None
    gaps: int = 0
    largest_gap_s: float | None = None
    zero_stamps: int = 0
    empty_frame_ids: int = 0
    scans_nonfinite: int = 0  # scans with at least one NaN/inf range
    beams_nonfinite: int = 0
    clock_offset_s: float | None = None  # first stamp minus the median first stamp, if > 1 s
    imu_zero_readings: int = 0  # IMU messages whose accelerations and rates are all zero


@dataclass
class LogInfo:
    path: str
    format: str
    size_bytes: int
    topics: list[TopicStats]
    start: float | None  # header-stamp span over all topics
    end: float | None
    duration_s: float | None
    log_start: float | None  # receive-time span, when the format records one
    log_end: float | None
    messages_read: int
    skipped: dict[str, int]
    read_problems: list[str]
    problems: list[str]  # one line each, for people

    def to_dict(self) -> dict[str, Any]:
        return _json_safe(asdict(self))

    def topic(self, name: str) -> TopicStats:
        for t in self.topics:
            if t.name == name:
                return t
        raise KeyError(name)


def _json_safe(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


class _TopicAcc:
    """Running statistics of one topic."""

    def __init__(self) -> None:
        self.items = 0
        self.first: float | None = None
        self.last: float | None = None
        self.frames: set[str] = set()
        self.streams: dict[str, _Stream] = {}
        self.zero = 0
        self.empty_frames = 0
        self.scans_nonfinite = 0
        self.beams_nonfinite = 0
        self.imu_zero = 0
        self.static = False

    def add(self, msg: Any) -> None:
        self.items += 1
        t = msg.stamp
        if isinstance(msg, TransformStamped):
            key = msg.child
            frame = f"{msg.parent}->{msg.child}"
            empty = not msg.parent or not msg.child
            self.static = self.static or msg.static
        else:
            key = ""
            frame = msg.frame_id
            empty = not frame
        if empty:
            self.empty_frames += 1
        if len(self.frames) < MAX_FRAME_IDS:
            self.frames.add(frame)
        if isinstance(msg, Imu) and not (
            msg.linear_acceleration.any() or msg.angular_velocity.any()
        ):
            self.imu_zero += 1
        if isinstance(msg, LaserScan):
            bad = msg.ranges.size - int(np.count_nonzero(np.isfinite(msg.ranges)))
            if bad:
                self.scans_nonfinite += 1
                self.beams_nonfinite += bad
        if t == 0.0:
            self.zero += 1
            return
        if self.first is None or t < self.first:
            self.first = t
        if self.last is None or t > self.last:
            self.last = t
        s = self.streams.get(key)
        if s is None:
            s = self.streams[key] = _Stream()
        s.add(t)


def inspect_log(
    path: str | Path,
    progress: Callable[[int, int], None] | None = None,
    **reader_options: Any,
) -> LogInfo:
    """Read every supported message once and summarise topics, spans and stamp problems.

    ``progress(done, total)`` is called every few thousand records (total from the index).
    """
    p = Path(path)
    with open_log(p, **reader_options) as reader:
        topic_infos = reader.topics()
        total = sum(max(t.count, 0) for t in topic_infos if t.kind)
        accs: dict[str, _TopicAcc] = {}
        report = reader.report
        step = 2000
        next_report = step
        for topic, msg in reader.messages():
            acc = accs.get(topic)
            if acc is None:
                acc = accs[topic] = _TopicAcc()
            acc.add(msg)
            if progress is not None:
                done = report.total_read
                if done >= next_report:
                    progress(done, total)
                    next_report = done + step
        if progress is not None:
            progress(report.total_read, total)
        log_start = getattr(reader, "start_time", None)
        log_end = getattr(reader, "end_time", None)
        fmt = str(getattr(reader, "format", p.suffix.lstrip(".") or "log"))
        stats = [
            _topic_stats(t.name, t.msgtype, t.kind, t.count, accs, report.read) for t in topic_infos
        ]
        # Topics seen in messages but absent from topics() (readers without an index).
        listed = {t.name for t in topic_infos}
        for name in sorted(set(accs) - listed):
            stats.append(_topic_stats(name, "", "?", -1, accs, report.read))
        info = LogInfo(
            path=str(p),
            format=fmt,
            size_bytes=_size(p),
            topics=stats,
            start=None,
            end=None,
            duration_s=None,
            log_start=log_start,
            log_end=log_end,
            messages_read=report.total_read,
            skipped=dict(report.skipped),
            read_problems=list(report.problems),
            problems=[],
        )
    _overall(info)
    info.problems = _problem_lines(info)
    return info


def _size(p: Path) -> int:
    if p.is_dir():
        return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
    return p.stat().st_size


def _topic_stats(
    name: str, msgtype: str, kind: str, index_count: int, accs: dict[str, _TopicAcc], read: Any
) -> TopicStats:
    acc = accs.get(name)
    records = int(read.get(name, 0))
    ts = TopicStats(name=name, msgtype=msgtype, kind=kind, count=records if kind else index_count)
    if acc is None:
        return ts
    if kind == "TransformStamped":
        ts.transforms = acc.items
    ts.static = acc.static
    ts.frame_ids = sorted(acc.frames)
    ts.zero_stamps = acc.zero
    ts.empty_frame_ids = acc.empty_frames
    ts.scans_nonfinite = acc.scans_nonfinite
    ts.beams_nonfinite = acc.beams_nonfinite
    ts.imu_zero_readings = acc.imu_zero
    ts.first_stamp, ts.last_stamp = acc.first, acc.last
    if acc.first is not None and acc.last is not None:
        ts.span_s = acc.last - acc.first
        if ts.span_s > 0 and records > 1:
            ts.rate_hz = (records - 1) / ts.span_s
    merged: dict[int, int] = {}
    for s in acc.streams.values():
        ts.out_of_order += s.out_of_order
        ts.duplicate_stamps += s.duplicates
        median, gaps = _gaps(s.hist)
        if gaps:
            ts.gaps += gaps
            ts.largest_gap_s = max(ts.largest_gap_s or 0.0, s.max_period)
        for b, n in s.hist.items():
            merged[b] = merged.get(b, 0) + n
    median, _ = _gaps(merged)
    ts.median_period_s = median
    return ts


def _overall(info: LogInfo) -> None:
    timed = [t for t in info.topics if t.first_stamp is not None and not t.static]
    if not timed:
        return
    info.start = min(t.first_stamp for t in timed if t.first_stamp is not None)
    info.end = max(t.last_stamp for t in timed if t.last_stamp is not None)
    info.duration_s = info.end - info.start
    by_first = sorted(timed, key=lambda t: t.first_stamp or 0.0)
    median = by_first[(len(by_first) - 1) // 2]
    assert median.first_stamp is not None
    for t in timed:
        assert t.first_stamp is not None
        off = t.first_stamp - median.first_stamp
        if abs(off) > CLOCK_TOLERANCE_S and not _one_clock(info, t, median):
            t.clock_offset_s = off


def _one_clock(info: LogInfo, t: TopicStats, ref: TopicStats) -> bool:
    """Without informative receive times (CARMEN and rover logs have none; a log whose
    receive span is its header span, e.g. one ``surveyor preprocess`` wrote, tells nothing
    more) a topic that starts apart from the others but covers at least half of the same
    time span is on their clock: what ``preprocess --sync auto`` concludes (and then leaves
    the stamps alone), so there is nothing to suggest."""
    if info.log_start is not None and info.log_end is not None:
        assert info.start is not None and info.end is not None
        moved = max(abs(info.log_start - info.start), abs(info.log_end - info.end))
        if moved > CLOCK_TOLERANCE_S:
            return False  # receive times: the sync estimates the offset from them
    first, last = t.first_stamp or 0.0, t.last_stamp or 0.0
    r_first, r_last = ref.first_stamp or 0.0, ref.last_stamp or 0.0
    overlap = min(last, r_last) - max(first, r_first)
    shorter = min(last - first, r_last - r_first)
    return shorter > 0 and overlap >= 0.5 * shorter


def _problem_lines(info: LogInfo) -> list[str]:
    out: list[str] = []
    for t in info.topics:
        n = t.name
        if t.out_of_order:
            out.append(f"{n}: {t.out_of_order} header stamps earlier than the previous one")
        if t.duplicate_stamps:
            out.append(f"{n}: {t.duplicate_stamps} duplicated header stamps")
        if t.gaps:
            out.append(
                f"{n}: {t.gaps} gaps longer than {GAP_FACTOR:g}x the median period "
                f"({t.median_period_s:.3g} s), largest {t.largest_gap_s:.3g} s"
            )
        if t.clock_offset_s is not None:
            side = "after" if t.clock_offset_s > 0 else "before"
            out.append(
                f"{n}: first stamp {abs(t.clock_offset_s):.3g} s {side} the other topics "
                "(another clock?)"
            )
        if t.empty_frame_ids:
            out.append(f"{n}: {t.empty_frame_ids} messages with an empty frame id")
        if t.zero_stamps and not t.static:
            out.append(f"{n}: {t.zero_stamps} messages stamped 0 (unset header)")
        if t.beams_nonfinite:
            out.append(f"{n}: {t.beams_nonfinite} NaN/inf ranges in {t.scans_nonfinite} scans")
        if t.imu_zero_readings:
            out.append(f"{n}: {t.imu_zero_readings} IMU readings all zero (dead sensor?)")
        if not t.kind:
            out.append(f"{n}: type {t.msgtype} is not read by surveyor")
    if info.skipped:
        why = ", ".join(f"{v} {k}" for k, v in sorted(info.skipped.items()))
        out.append(f"reader skipped {sum(info.skipped.values())} records ({why})")
    return out


def suggest_fixes(info: LogInfo) -> list[str]:
    """``surveyor preprocess`` options that would repair what :func:`inspect_log` found."""
    out: list[str] = []
    timed = [t for t in info.topics if t.first_stamp is not None and not t.static]
    scans = [t.name for t in timed if t.kind in ("LaserScan", "PointCloud")]
    imus = [t for t in info.topics if t.kind == "Imu"]
    off = [t.name for t in timed if t.clock_offset_s is not None]
    if off:
        ref = f" --reference {scans[0]}" if scans else ""
        out.append(
            f"clocks differ ({', '.join(off)}): surveyor preprocess --sync auto{ref} "
            "estimates and removes the offsets"
        )
    disorder = [t.name for t in timed if t.out_of_order]
    if disorder:
        out.append(
            f"stamps out of order on {', '.join(disorder)}: surveyor preprocess reorders them "
            "(--set sensors.dispatch.reorder_window_s=S widens the window)"
        )
    dups = [t.name for t in timed if t.duplicate_stamps]
    if dups:
        out.append(f"duplicated stamps on {', '.join(dups)}: surveyor preprocess drops them")
    empty = [t for t in info.topics if t.empty_frame_ids]
    if empty:
        frames = " ".join(
            f"--frame {t.name}={'imu_link' if t.kind == 'Imu' else 'FRAME'}" for t in empty
        )
        out.append(f"empty frame ids: surveyor preprocess {frames}")
    zero = [t.name for t in info.topics if t.zero_stamps and not t.static]
    if zero:
        out.append(f"unset stamps on {', '.join(zero)}: surveyor preprocess uses receive times")
    dead = [t.name for t in imus if t.imu_zero_readings]
    gappy = [t.name for t in imus if t.gaps]
    if dead or gappy:
        what = ", ".join(sorted(set(dead + gappy)))
        out.append(f"IMU dead or silent at times ({what}): surveyor preprocess --virtual-imu auto")
    elif not imus and scans and any(t.kind == "PointCloud" for t in timed):
        out.append(
            "no IMU for 3D SLAM: surveyor preprocess --virtual-imu on adds a gravity-only one"
        )
    return out
