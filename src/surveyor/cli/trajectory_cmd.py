"""``surveyor trajectory LOG -o OUT.tum``: export a pose topic of a log as a TUM trajectory."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from surveyor.cli.common import cli_errors, say


def register(app: typer.Typer) -> None:
    @app.command("trajectory")
    def trajectory_cmd(
        log: Annotated[Path, typer.Argument(metavar="LOG", help="Bag, MCAP or CARMEN log.")],
        out: Annotated[
            Path, typer.Option("-o", "--out", metavar="FILE", help="TUM file to write.")
        ],
        topic: Annotated[
            str | None,
            typer.Option(
                metavar="TOPIC", help="Odometry/PoseStamped topic (default: first odometry)."
            ),
        ] = None,
    ) -> None:
        """Export the poses of an odometry or pose topic as a TUM trajectory."""
        from surveyor.io.pose_topic import trajectory_from_topic
        from surveyor.io.tum import write_tum

        with cli_errors():
            traj = trajectory_from_topic(log, topic)
            write_tum(out, traj)
            say(f"{len(traj)} poses, {traj.path_length():.1f} m → {out}")
