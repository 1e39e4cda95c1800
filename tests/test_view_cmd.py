"""``surveyor view``: the run.mcap replayed over Foxglove's WebSocket protocol, bound to
127.0.0.1 only, ended cleanly by Ctrl-C."""

from __future__ import annotations

import base64
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from surveyor.core.errors import InputError
from surveyor.core.messages import LaserScan, TransformStamped
from surveyor.io.ros2_mcap_writer import Ros2McapWriter, occupancy_grid_message
from surveyor.pipelines.view_server import McapReplay


@pytest.fixture(scope="module")
def job(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A job folder whose run.mcap holds a map, 20 scans and their tf (2 s of log)."""
    out = tmp_path_factory.mktemp("job")
    with Ros2McapWriter(out / "run.mcap") as w:
        w.write("/map", occupancy_grid_message(np.full((4, 5), 0.2), 0.1, (0.0, 0.0, 0.0), 1.0))
        for i in range(20):
            t = 1.0 + 0.1 * i
            q = np.array([0.0, 0.0, 0.0, 1.0])
            w.write("/tf", TransformStamped(t, "map", "base_link", np.array([t, 0.0, 0.0]), q))
            w.write("/scan", LaserScan(t, "laser", -1.0, 0.5, np.ones(5, dtype=np.float32)))
    return out


def _listening(port: int) -> list[str]:
    """The local addresses listening on TCP ``port`` (from /proc/net/tcp and tcp6)."""
    out = []
    for name in ("tcp", "tcp6"):
        f = Path(f"/proc/net/{name}")
        if not f.exists():
            continue
        for line in f.read_text().splitlines()[1:]:
            cols = line.split()
            addr, p = cols[1].split(":")
            if int(p, 16) == port and cols[3] == "0A":  # 0A: LISTEN
                out.append(addr)
    return out


def _other_address() -> str | None:
    """This machine's address on a non-loopback interface, if it has one."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # TEST-NET: no packet is sent for a UDP connect
            a = s.getsockname()[0]
    except OSError:
        return None
    return None if a.startswith("127.") else a


def _handshake(port: int) -> bytes:
    """A WebSocket upgrade to the server, then what it sends first (its channel adverts)."""
    key = base64.b64encode(os.urandom(16)).decode()
    request = (
        f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
    )
    data = b""
    with socket.create_connection(("127.0.0.1", port), timeout=3) as s:
        s.sendall(request.encode())
        deadline = time.monotonic() + 3
        while b"/scan" not in data and time.monotonic() < deadline:
            try:
                chunk = s.recv(65536)
            except TimeoutError:
                break
            if not chunk:
                break
            data += chunk
    return data


def test_server_binds_loopback_only_and_advertises_the_channels(job: Path) -> None:
    replay = McapReplay(job, port=0, rate=0.0)
    try:
        port = replay.start()
        assert port > 0
        bound = _listening(port)
        assert bound == ["0100007F"]  # 127.0.0.1, little-endian hex; no 0.0.0.0, no [::]
        other = _other_address()
        if other is not None:
            with pytest.raises(OSError):
                socket.create_connection((other, port), timeout=1).close()
        reply = _handshake(port)
        assert reply.startswith(b"HTTP/1.1 101")
        assert b"/map" in reply and b"/scan" in reply and b"sensor_msgs/msg/LaserScan" in reply
        stats = replay.run()
        assert stats.passes == 1 and stats.messages == 41
    finally:
        replay.stop()
    assert _listening(port) == []


def test_real_time_rate_paces_and_stop_ends_the_replay(job: Path) -> None:
    replay = McapReplay(job, port=0, rate=1.0)  # 1.9 s of log
    replay.start()
    done = threading.Thread(target=replay.run, kwargs={"loop": True})
    t0 = time.monotonic()
    done.start()
    time.sleep(0.5)
    assert 0 < replay.stats.messages < 41  # paced: not all sent at once
    replay.stop()
    done.join(timeout=3)
    assert not done.is_alive() and time.monotonic() - t0 < 2.0


def test_a_folder_without_run_mcap_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no run.mcap"):
        McapReplay(tmp_path)


def test_cli_serves_on_loopback_and_ctrl_c_ends_it_cleanly(job: Path) -> None:
    cmd = [sys.executable, "-m", "surveyor.cli.main", "view", str(job), "--port", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert "ws://127.0.0.1:" in line, line
        port = int(line.split("ws://127.0.0.1:")[1].split()[0])
        assert _listening(port) == ["0100007F"]
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, rest
    assert "stopped after" in rest and "Traceback" not in rest
