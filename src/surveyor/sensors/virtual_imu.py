"""Virtual IMU (seed 000 §3.2.2, Fig. 6): gravity-only IMU messages where a real one is missing.

3D SLAM (Cartographer's in particular) needs IMU data: gravity fixes the z axis. When a log has
no IMU, or the IMU stops or reports zeros (seed 000 Table 4: a failed sensor reading 0, 0, 0),
:class:`VirtualImu` inserts messages that say "at rest, upright": linear acceleration
``(0, 0, gravity)``, zero angular velocity, orientation unknown, marked ``virtual=True`` so
consumers can give their rates no weight. They are stamped on a fixed grid
``start_stamp + k / rate`` (the seed's IMU publisher starts at a stamp the user enters).

``enabled``:

* ``auto``: wherever the real IMU on the IMU topic is silent for longer than ``gap_s`` (two
  consecutive usable messages further apart, the start or end of the log further from the
  first or last one, or none at all: a log without an IMU gets virtual messages throughout),
  the grid instants in the silence get virtual messages, except within half a grid period of
  a real message, so the topic has no gap left; real messages whose acceleration and rates
  are all (near) zero are dead readings: removed and counted (``replaced``), and their span
  is filled;
* ``on``: every real message on the IMU topic is replaced, virtual messages throughout;
* ``off``: nothing changes.

Works on a stream already in stamp order (after :mod:`surveyor.sensors.ordered_dispatch`) and
keeps it in order; to know whether a real message follows within ``gap_s`` it holds the stream
back by ``gap_s`` of data time. Inside a gap of the whole stream longer than
``max_stream_gap_s`` (nothing logged at all, or a stamp jump) nothing is generated.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from surveyor.core.messages import Imu, Message

Item = tuple[str, Message]


class VirtualImuOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    enabled: Literal["auto", "on", "off"] = "auto"
    topic: str | None = Field(None, description="IMU topic; default: the log's IMU, else /imu")
    frame_id: str = Field("imu_link", description="frame of virtual messages with no real IMU")
    rate: float = Field(100.0, gt=0, description="Hz")
    start_stamp: float | None = Field(None, description="first virtual stamp; default: the log's")
    gravity: float = Field(9.8, gt=0, description="m/s^2 on +z (seed 000: 9.8)")
    gap_s: float = Field(0.1, gt=0, description="auto: fill real-IMU silences longer than this")
    zero_threshold: float = Field(
        1e-6, ge=0, description="auto: a reading with every component below this is dead"
    )
    max_stream_gap_s: float = Field(
        5.0, gt=0, description="no virtual messages inside a gap of the whole log this long"
    )

    @field_validator("enabled", mode="before")
    @classmethod
    def _yaml_switch(cls, v: object) -> object:
        # YAML 1.1 reads a bare on/off as a boolean
        return {True: "on", False: "off"}.get(v, v) if isinstance(v, bool) else v


DEFAULT_TOPIC = "/imu"


def virtual_imu_message(stamp: float, frame_id: str, gravity: float = 9.8) -> Imu:
    """One gravity-only IMU message (the seed's IMU publisher output)."""
    return Imu(
        stamp=stamp,
        frame_id=frame_id,
        angular_velocity=np.zeros(3),
        linear_acceleration=np.array((0.0, 0.0, gravity)),
        orientation=None,
        virtual=True,
    )


def is_dead_reading(msg: Imu, threshold: float) -> bool:
    """All acceleration and rate components (near) zero: no accelerometer at rest reads that."""
    a, w = msg.linear_acceleration, msg.angular_velocity
    return bool(np.all(np.abs(a) <= threshold) and np.all(np.abs(w) <= threshold))


class VirtualImu:
    """Stream filter: ``process`` each ordered ``(topic, msg)``, then ``flush`` at the end."""

    def __init__(self, options: VirtualImuOptions | None = None) -> None:
        self.options = opt = options or VirtualImuOptions()
        self.topic = opt.topic or DEFAULT_TOPIC
        self.generated = 0
        self.replaced = 0  # real messages removed (dead readings, or all of them with "on")
        self._frame = opt.frame_id
        self._period = 1.0 / opt.rate
        self._k = 0  # next grid index
        self._start = opt.start_stamp
        # (stamp, item); a removed real message leaves None: its time still drives the grid
        self._pending: deque[tuple[float, Item | None]] = deque()
        self._real: deque[float] = deque()  # usable real IMU stamps not yet passed by the grid
        self._last_real: float | None = None  # the latest one the grid has passed
        self._newest = -math.inf
        self._prev: float | None = None  # stamp of the last item let through
        self._first: float | None = None  # the stream's first stamp
        self._active = opt.enabled != "off"

    def process(self, topic: str, msg: Message) -> list[Item]:
        if not self._active:
            return [(topic, msg)]
        if self._first is None:
            self._first = msg.stamp
        if self._start is None:
            self._start = msg.stamp
        if topic == self.topic and isinstance(msg, Imu):
            # Virtual messages already in the input (a log preprocessed before) cover their
            # instants like real ones; "on" regenerates everything.
            dead = not msg.virtual and is_dead_reading(msg, self.options.zero_threshold)
            if self.options.enabled == "on" or dead:
                self.replaced += 1
                if msg.frame_id:
                    self._frame = msg.frame_id
                self._pending.append((msg.stamp, None))
                self._newest = max(self._newest, msg.stamp)
                return self._emit(final=False)
            self._real.append(msg.stamp)
            self._frame = msg.frame_id or self._frame
        self._pending.append((msg.stamp, (topic, msg)))
        if msg.stamp > self._newest:
            self._newest = msg.stamp
        return self._emit(final=False)

    def flush(self) -> list[Item]:
        if not self._active:
            return []
        return self._emit(final=True)

    def _emit(self, final: bool) -> list[Item]:
        out: list[Item] = []
        horizon = self._newest - self.options.gap_s
        pending = self._pending
        while pending and (final or pending[0][0] <= horizon):
            stamp, item = pending.popleft()
            self._fill_until(stamp, out, final)
            if item is not None:
                out.append(item)
        return out

    def _fill_until(self, stamp: float, out: list[Item], final: bool) -> None:
        """Virtual messages at the grid instants up to ``stamp`` that no real message covers."""
        assert self._start is not None
        prev = self._start if self._prev is None else self._prev
        self._prev = stamp
        if stamp - prev > self.options.max_stream_gap_s:
            # Nothing at all was logged in between (or a stamp jumped): nothing to fill.
            self._k = max(self._k, math.ceil((stamp - self._start) / self._period))
        gap = self.options.gap_s
        half = 0.5 * self._period
        real = self._real
        always = self.options.enabled == "on"
        while True:
            g = self._start + self._k * self._period
            if g > stamp:
                return
            self._k += 1
            if not always:
                while real and real[0] <= g:
                    self._last_real = real.popleft()
                r0 = self._last_real
                # held back by gap_s, every real message up to g + gap_s is known
                r1 = real[0] if real and real[0] <= g + gap else None
                # the silence around g: between real messages, or the log's ends
                lo = r0 if r0 is not None else self._first
                hi = r1 if r1 is not None else (self._newest if final else None)
                if lo is not None and hi is not None and hi - lo <= gap:
                    continue  # the real IMU is alive here (or the silence is too short)
                if (r0 is not None and g - r0 < half) or (r1 is not None and r1 - g < half):
                    continue  # next to a real message: the grid would crowd it
            out.append((self.topic, virtual_imu_message(g, self._frame, self.options.gravity)))
            self.generated += 1
