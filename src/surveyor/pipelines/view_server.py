"""Replay a job folder's ``run.mcap`` live to Foxglove over foxglove-sdk's WebSocket server.

The server binds the loopback interface only (:data:`HOST`, never every interface): whoever can
reach the port can read the run. Each channel of the file becomes a server channel with the
same schema (``ros2msg``) and encoding (``cdr``); the messages are sent as their raw bytes, at
their log times scaled by ``rate`` (0: as fast as possible). Channels with a single message in
the file (the map, ``/tf_static``, the trajectory) are "latched": sent again whenever a client
subscribes, so a viewer that connects late still gets them.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from surveyor.core.errors import InputError

HOST = "127.0.0.1"  # loopback only: the replay is not served to the network
DEFAULT_PORT = 8765  # Foxglove's usual WebSocket port


@dataclass
class ReplayStats:
    """What a replay sent."""

    passes: int = 0  # times through the file
    messages: int = 0  # messages sent, latched re-sends included
    topics: list[str] = field(default_factory=list)


def run_mcap(folder_or_file: str | Path) -> Path:
    """The ``run.mcap`` of a job folder (or the file itself)."""
    p = Path(folder_or_file)
    f = p / "run.mcap" if p.is_dir() else p
    if not f.is_file():
        raise InputError(str(p), "no run.mcap here (a finished surveyor job folder has one)")
    return f


class McapReplay:
    """A WebSocket server on ``HOST:port`` replaying one MCAP file (``port`` 0: any free one).

    :meth:`start` opens the server, :meth:`run` sends the file (blocking; returns when done or
    when :meth:`stop` is called from another thread), :meth:`stop` closes the server.
    """

    def __init__(self, path: str | Path, port: int = DEFAULT_PORT, rate: float = 1.0) -> None:
        if rate < 0:
            raise InputError(str(path), f"replay rate must be >= 0, got {rate}")
        self.path = run_mcap(path)
        self.requested_port = port
        self.rate = rate
        self.stats = ReplayStats()
        self._stop = threading.Event()
        # foxglove's objects may not be used from two threads at once (a log from the replay
        # thread while another closes the server raises "Already mutably borrowed"): sends and
        # the close hold this lock
        self._lock = threading.Lock()
        self._resend = threading.Event()
        self._server: Any = None
        self._ctx: Any = None
        self._channels: dict[int, Any] = {}  # mcap channel id → foxglove channel
        self._latched: dict[int, tuple[bytes, int]] = {}  # mcap channel id → (data, log time)
        self._single: set[int] = set()

    @property
    def port(self) -> int:
        if self._server is None:
            raise RuntimeError("the server is not started")
        return int(self._server.port)

    def start(self) -> int:
        """Open the server and advertise the file's channels; returns the port."""
        import foxglove

        ctx = self._ctx = foxglove.Context()  # kept: dropping it closes the channels
        self._advertise(ctx)
        replay = self

        class _Listener(foxglove.ServerListener):
            def on_subscribe(self, client: Any, channel: Any) -> None:
                replay._resend.set()  # sent by the replay thread, not in the server's callback

        self._server = foxglove.start_server(
            name=f"surveyor view {self.path.parent.name}",
            host=HOST,
            port=self.requested_port,
            context=ctx,
            server_listener=_Listener(),
            capabilities=[foxglove.Capability.Time],  # the clock follows the log times
        )
        return self.port

    def _advertise(self, ctx: Any) -> None:
        import foxglove
        from mcap.reader import make_reader

        with self.path.open("rb") as f:
            summary = make_reader(f).get_summary()
        if summary is None:
            raise InputError(str(self.path), "the MCAP file has no summary (unfinished write?)")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        for cid, ch in summary.channels.items():
            sc = summary.schemas.get(ch.schema_id)
            schema = None
            if sc is not None:
                schema = foxglove.Schema(name=sc.name, encoding=sc.encoding, data=sc.data)
            self._channels[cid] = foxglove.Channel(
                ch.topic, schema=schema, message_encoding=ch.message_encoding, context=ctx
            )
            if counts.get(cid, 0) == 1:
                self._single.add(cid)
        self.stats.topics = sorted(ch.topic for ch in summary.channels.values())

    def run(self, loop: bool = False) -> ReplayStats:
        """Send the file once (``loop``: again and again until :meth:`stop`)."""
        if self._server is None:
            self.start()
        while not self._stop.is_set():
            self._one_pass()
            self.stats.passes += 1
            if not loop:
                break
        return self.stats

    def serve(self) -> None:
        """After :meth:`run`: keep the server up (latched messages to new subscribers) until
        :meth:`stop`."""
        while not self._stop.wait(0.2):
            self._send_latched_if_asked()

    def _one_pass(self) -> None:
        wall0 = time.monotonic()
        t0: int | None = None
        for cid, data, log_time in self._messages():
            if self._stop.is_set():
                return
            t0 = log_time if t0 is None else t0
            if self.rate > 0:
                due = wall0 + (log_time - t0) / 1e9 / self.rate
                while not self._stop.is_set() and time.monotonic() < due:
                    self._send_latched_if_asked()
                    self._stop.wait(min(0.05, max(due - time.monotonic(), 0.0)))
            self._send(cid, data, log_time)
            if cid in self._single:
                self._latched[cid] = (data, log_time)
            self._send_latched_if_asked()

    def _messages(self) -> Iterator[tuple[int, bytes, int]]:
        from mcap.reader import make_reader

        with self.path.open("rb") as f:
            for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
                yield channel.id, message.data, message.log_time

    def _send(self, cid: int, data: bytes, log_time: int) -> None:
        with self._lock:
            server = self._server
            if server is None:  # stopped meanwhile
                return
            self._channels[cid].log(data, log_time=log_time)
            server.broadcast_time(log_time)
            self.stats.messages += 1

    def _send_latched_if_asked(self) -> None:
        if self._resend.is_set():
            self._resend.clear()
            for cid, (data, log_time) in list(self._latched.items()):
                self._send(cid, data, log_time)

    def request_stop(self) -> None:
        """Make :meth:`run` / :meth:`serve` return (safe from a signal handler)."""
        self._stop.set()

    @property
    def stopping(self) -> bool:
        return self._stop.is_set()

    def stop(self) -> None:
        """End :meth:`run` / :meth:`serve` and close the server (idempotent)."""
        self._stop.set()
        with self._lock:
            if self._server is not None:
                self._server.stop()
                self._server = None
