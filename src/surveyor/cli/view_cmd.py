"""``surveyor view DIR [--port N] [--rate R] [--loop]``: replay a finished job's ``run.mcap``
live to Foxglove (ws://127.0.0.1:PORT; loopback only), until Ctrl-C."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, say

DirArg = Annotated[
    Path, typer.Argument(metavar="DIR", help="A job folder with run.mcap (or the .mcap file).")
]
PortOpt = Annotated[int, typer.Option(metavar="N", help="WebSocket port (0: any free one).")]
RateOpt = Annotated[
    float, typer.Option(metavar="R", help="Replay speed: 1 real time, 2 twice as fast, 0 no wait.")
]
LoopOpt = Annotated[bool, typer.Option("--loop", help="Replay again and again.")]


def view_cmd(dir: DirArg, port: PortOpt = 8765, rate: RateOpt = 1.0, loop: LoopOpt = False) -> None:
    """Serve DIR's run.mcap over Foxglove's WebSocket protocol on 127.0.0.1 only."""
    with cli_errors():
        from surveyor.core.errors import ConfigError
        from surveyor.pipelines.view_server import HOST, McapReplay

        if not 0 <= port <= 65535:
            raise ConfigError(f"--port {port}: expected 0..65535")
        replay = McapReplay(dir, port=port, rate=rate)
        # Ctrl-C only asks the replay to end: a KeyboardInterrupt raised inside one of
        # foxglove's native calls could leave the server half closed
        previous = signal.signal(signal.SIGINT, lambda _s, _f: replay.request_stop())
        try:
            bound = replay.start()
            say(f"serving {replay.path} on ws://{HOST}:{bound} ({', '.join(replay.stats.topics)})")
            say("open it in Foxglove: Open connection → Foxglove WebSocket; Ctrl-C stops")
            stats = replay.run(loop=loop)
            if not replay.stopping:
                say(f"sent {stats.messages} messages; serving the latched ones until Ctrl-C")
                replay.serve()
            say(f"stopped after {replay.stats.messages} messages")
        finally:
            replay.stop()
            signal.signal(signal.SIGINT, previous)


def register(app: typer.Typer) -> None:
    app.command("view", help="Replay a job folder's run.mcap live to Foxglove (127.0.0.1).")(
        view_cmd
    )
