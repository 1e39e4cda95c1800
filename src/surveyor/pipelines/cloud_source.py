"""The input side of the 3D jobs: point clouds (and IMU samples, when the log has them) from a
ROS bag / MCAP, a ``surveyor sim`` 3D output folder, or a KITTI sequence folder of ``*.bin``.

Every input yields :class:`CloudFrame` and :class:`~surveyor.core.messages.Imu` items in log
order. Clouds that cannot be used (empty, or no finite point) are skipped and counted in the
source's :class:`~surveyor.io.read_report.ReadReport`, with a one-line message naming the
record; a bad record never ends the run.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError
from surveyor.core.messages import Imu, PointCloud, TransformStamped
from surveyor.io.kitti_files import read_kitti_times
from surveyor.io.log_reader import LogReader, open_log, topic_list
from surveyor.io.read_report import ReadReport

KITTI_PERIOD = 0.1  # s between KITTI sweeps (10 Hz Velodyne) when the folder has no times.txt


@dataclass(slots=True)
class CloudFrame:
    index: int  # 0, 1, ... over the clouds used
    stamp: float  # s: the sweep stamp the per-point times refer to
    points: NDArray[np.float32]  # (N, 3) in the sensor frame, all finite
    times: NDArray[np.float64] | None  # per-point offsets (s) from ``stamp``
    frame_id: str
    record: str  # where it came from, for messages: "/points #12", "000042.bin"


def _finite(points: NDArray[np.float32]) -> NDArray[np.bool_]:
    return np.isfinite(points).all(axis=1)


class CloudSource:
    """Clouds and IMU samples of one input; use as a context manager."""

    def __init__(
        self,
        path: str | Path,
        cloud_topic: str | None = None,
        imu_topic: str | None = None,
        use_imu: bool = True,
    ) -> None:
        self.path = Path(path)
        self.report = ReadReport(str(self.path))
        self.kind = "log"
        self._bins: list[Path] = []
        self._stamps: NDArray[np.float64] | None = None
        self._reader: LogReader | None = None
        self.cloud_topic: str | None = None
        self.imu_topic: str | None = None
        self.tf_topics: list[str] = []
        if self.path.is_dir() and not (self.path / "metadata.yaml").exists():
            self._open_folder(cloud_topic, imu_topic, use_imu)
        else:
            self._open_log(self.path, cloud_topic, imu_topic, use_imu)

    # --- opening ------------------------------------------------------------------------

    def _open_folder(self, cloud_topic: str | None, imu_topic: str | None, use_imu: bool) -> None:
        folder = self.path / "velodyne" if (self.path / "velodyne").is_dir() else self.path
        bins = sorted(folder.glob("*.bin"))
        if bins:
            self.kind = "kitti"
            self._bins = bins
            self._stamps = _kitti_stamps(self.path, folder, len(bins))
            return
        logs = sorted(p for p in self.path.iterdir() if p.suffix in (".mcap", ".bag", ".db3"))
        if len(logs) != 1:
            raise InputError(
                str(self.path),
                "a folder to map in 3D holds KITTI *.bin sweeps or one log (.mcap/.bag/.db3); "
                f"found {len(logs)} logs and no *.bin",
            )
        self._open_log(logs[0], cloud_topic, imu_topic, use_imu)

    def _open_log(
        self, path: Path, cloud_topic: str | None, imu_topic: str | None, use_imu: bool
    ) -> None:
        reader = open_log(path)
        try:
            infos = reader.topics()
            clouds = [t.name for t in infos if t.kind == "PointCloud"]
            imus = [t.name for t in infos if t.kind == "Imu"]
            if cloud_topic is not None and cloud_topic not in clouds:
                raise InputError(
                    str(path), f"no PointCloud2 topic {cloud_topic} ({topic_list(infos)})"
                )
            if not clouds:
                raise InputError(str(path), f"no PointCloud2 topic to map ({topic_list(infos)})")
            if imu_topic is not None and imu_topic not in imus:
                raise InputError(str(path), f"no Imu topic {imu_topic} ({topic_list(infos)})")
        except BaseException:
            reader.close()
            raise
        self.cloud_topic = cloud_topic or clouds[0]
        self.imu_topic = (imu_topic or (imus[0] if imus else None)) if use_imu else None
        # the mounts (IMU → LiDAR rotation): static transforms, wherever the log keeps them
        self.tf_topics = [t.name for t in infos if t.kind == "TransformStamped"]
        self._reader = reader
        self._counts = {t.name: t.count for t in infos}
        self.report = reader.report

    # --- reading ------------------------------------------------------------------------

    @property
    def total_clouds(self) -> int:
        """Clouds in the input (-1 when the log does not say)."""
        if self.kind == "kitti":
            return len(self._bins)
        return int(self._counts.get(self.cloud_topic or "", -1))

    def items(self) -> Iterator[CloudFrame | Imu | TransformStamped]:
        """The clouds (and IMU samples, static transforms) in log order."""
        if self.kind == "kitti":
            yield from self._kitti_frames()
            return
        assert self._reader is not None and self.cloud_topic is not None
        topics = [self.cloud_topic] + ([self.imu_topic] if self.imu_topic else [])
        topics += self.tf_topics if self.imu_topic else []
        n = seen = 0
        for topic, msg in self._reader.messages(topics):
            if isinstance(msg, Imu):
                yield msg
                continue
            if isinstance(msg, TransformStamped):
                if msg.static:
                    yield msg
                continue
            if not isinstance(msg, PointCloud):
                continue
            seen += 1
            frame = self._frame(msg, n, f"{topic} #{seen}")
            if frame is not None:
                n += 1
                yield frame

    def _frame(self, msg: PointCloud, index: int, record: str) -> CloudFrame | None:
        pts = np.asarray(msg.points, dtype=np.float32).reshape(-1, 3)
        ok = _finite(pts)
        if msg.dropped:  # the decoder already left them out
            self.report.skipped["non-finite points dropped"] += msg.dropped
        if not ok.any():
            total = len(pts) + msg.dropped
            self.report.skip("cloud without a finite point", record, f"{total} points")
            return None
        times = None if msg.times is None else np.asarray(msg.times, np.float64)
        if not ok.all():
            self.report.skipped["non-finite points dropped"] += int((~ok).sum())
            pts = pts[ok]
            times = None if times is None else times[ok]
        return CloudFrame(index, float(msg.stamp), pts, times, msg.frame_id, record)

    def _kitti_frames(self) -> Iterator[CloudFrame]:
        from surveyor.io.kitti_files import read_kitti_bin

        assert self._stamps is not None
        n = 0
        for path, stamp in zip(self._bins, self._stamps, strict=True):
            try:
                pts = read_kitti_bin(path).points
            except InputError as e:
                self.report.skip("unreadable sweep", path.name, e.what)
                continue
            self.report.count("velodyne")
            frame = self._frame(PointCloud(float(stamp), "velodyne", pts), n, path.name)
            if frame is not None:
                n += 1
                yield frame

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()

    def __enter__(self) -> CloudSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _kitti_stamps(seq: Path, folder: Path, n: int) -> NDArray[np.float64]:
    """Sweep stamps from the sequence's ``times.txt`` (one per sweep), else every 0.1 s."""
    for cand in (seq / "times.txt", folder / "times.txt", folder.parent / "times.txt"):
        if cand.is_file():
            t = read_kitti_times(cand)
            if len(t) < n:
                raise InputError(str(cand), f"{len(t)} times for {n} sweeps")
            return t[:n]
    return np.arange(n, dtype=np.float64) * KITTI_PERIOD
