"""``surveyor plot-map MAP.yaml [TRAJ.tum ...] -o OUT.png``: trajectories drawn over a map.

``--odometry-from LOG`` adds the log's own odometry (an Odometry topic as recorded, or wheel
ticks / speed integrated), moved so it starts at the first trajectory's first pose: the
drift of odometry alone then shows against the map and the SLAM path.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from surveyor.cli.common import cli_errors, say
from surveyor.core.errors import InputError

if TYPE_CHECKING:
    import numpy as np

    from surveyor.core.trajectory import Trajectory


def log_odometry(path: Path, topic: str | None = None) -> Trajectory:
    """The odometry of a log: its Odometry topic, else its wheel states integrated."""
    from surveyor.core.messages import WheelState
    from surveyor.core.trajectory import Trajectory
    from surveyor.io.log_reader import open_log, topic_list
    from surveyor.io.pose_topic import trajectory_from_topic
    from surveyor.odometry.wheel_odometry import integrate_wheel_states
    from surveyor.odometry.wheel_params import WheelParams

    with open_log(path) as log:
        kinds = {t.name: t.kind for t in log.topics()}
        if topic is None:
            topic = next((n for n, k in kinds.items() if k == "Odometry"), None) or next(
                (n for n, k in kinds.items() if k == "WheelState"), None
            )
            if topic is None:
                there = topic_list(log.topics())
                raise InputError(str(path), f"no Odometry or WheelState topic ({there})")
        if kinds.get(topic) != "WheelState":
            return trajectory_from_topic(path, topic)
        params = WheelParams.of_reader(log)
        states = [m for _, m in log.messages([topic]) if isinstance(m, WheelState)]
    stamps, poses = integrate_wheel_states(states, params)
    if len(stamps) == 0:
        raise InputError(str(path), f"topic {topic!r} holds no usable wheel states")
    return Trajectory.from_se2(stamps, poses)


def anchor_at_start(traj: Trajectory, reference: Trajectory) -> np.ndarray:
    """``traj``'s 2D poses moved rigidly so that at ``reference``'s first stamp it is there."""
    from surveyor.core import se2

    poses = traj.se2()
    t0 = reference.stamps[0]
    at_t0 = se2.interpolate_trajectory(traj.stamps, poses, t0)[0]
    move = se2.compose(reference.se2()[0], se2.inverse(at_t0))
    return se2.compose(move, poses)


def register(app: typer.Typer) -> None:
    @app.command("plot-map")
    def plot_map_cmd(
        map_yaml: Annotated[
            Path, typer.Argument(metavar="MAP", help="map_server YAML (e.g. a map run's).")
        ],
        out: Annotated[Path, typer.Option("-o", "--out", metavar="PNG", help="PNG to write.")],
        trajectories: Annotated[
            list[Path] | None,
            typer.Argument(metavar="TRAJ...", help="TUM trajectories in the map frame."),
        ] = None,
        label: Annotated[
            list[str] | None,
            typer.Option(
                "--label", metavar="NAME", help="Legend name per TRAJ, in order (repeat)."
            ),
        ] = None,
        odometry_from: Annotated[
            Path | None,
            typer.Option(
                metavar="LOG", help="Log whose odometry (or integrated wheel ticks) is drawn too."
            ),
        ] = None,
        odometry_topic: Annotated[
            str | None,
            typer.Option(metavar="TOPIC", help="Odometry or WheelState topic of that log."),
        ] = None,
        odometry_label: Annotated[
            str | None, typer.Option(metavar="NAME", help="Legend name of the odometry path.")
        ] = None,
        title: Annotated[str, typer.Option(metavar="TEXT", help="Figure title.")] = "",
    ) -> None:
        """Draw trajectories over an occupancy map, with a legend and a scale bar."""
        from surveyor.io.map_files import read_map
        from surveyor.io.tum import read_tum
        from surveyor.viz.map_overlay import OverlayPath, plot_map_overlay

        with cli_errors():
            files = list(trajectories or [])
            names = list(label or [])
            if len(names) > len(files):
                raise typer.BadParameter(f"{len(names)} labels for {len(files)} trajectories")
            if not files and odometry_from is None:
                raise typer.BadParameter("give a trajectory or --odometry-from")
            occ = read_map(map_yaml)
            paths: list[OverlayPath] = []
            first: Trajectory | None = None
            for i, f in enumerate(files):
                traj = read_tum(f)
                if len(traj) == 0:
                    raise InputError(str(f), "trajectory holds no poses")
                first = first or traj
                name = names[i] if i < len(names) else f.stem
                paths.append(OverlayPath(name, traj.positions[:, :2]))
            if odometry_from is not None:
                odo = log_odometry(odometry_from, odometry_topic)
                xy = odo.positions[:, :2] if first is None else anchor_at_start(odo, first)[:, :2]
                name = odometry_label or (
                    "odometry only" + ("" if first is None else " (same start)")
                )
                paths.append(OverlayPath(name, xy))
            fig = plot_map_overlay(out, occ, paths, title=title)
            say(
                f"{len(paths)} paths over a {occ.width}x{occ.height} map "
                f"({occ.resolution:g} m/cell) → {fig.path} ({fig.width}x{fig.height} px)"
            )
