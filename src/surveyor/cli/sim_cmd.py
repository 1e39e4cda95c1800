"""``surveyor sim WORLD -o DIR``: simulate a robot and write a ROS 2 MCAP log with ground truth."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.text import Text

from surveyor.cli.common import cli_errors, console, make_console, out_folder, say, say_prefixed
from surveyor.cli.sim3d_cmd import WORLD_NAMES_3D

if TYPE_CHECKING:
    from surveyor.sim.config import SimConfig
    from surveyor.sim.simulate import SimResult
    from surveyor.sim.worlds import World

# The built-in worlds (surveyor.sim.worlds.list_worlds(), which a test compares with this),
# named here so that `surveyor --help` need not import the simulator.
WORLD_NAMES = ("office", "corridor", "loop")

_WORLD_HELP = f"built-in world: {', '.join(WORLD_NAMES)}; 3D: {', '.join(WORLD_NAMES_3D)}"

out_console = make_console()


def sim(
    world: str = typer.Argument(..., metavar="WORLD", help=_WORLD_HELP),
    out: Path = typer.Option(..., "-o", "--out", metavar="DIR", help="output folder"),
    seed: int = typer.Option(0, "--seed", metavar="N", help="random seed: same seed, same log"),
    duration: float | None = typer.Option(
        None, "--duration", metavar="S", help="robot time (s); default: the world's route once"
    ),
    config: Path | None = typer.Option(
        None, "--config", metavar="FILE", help="YAML with SimConfig sections"
    ),
    overrides: list[str] = typer.Option(
        [],
        "--set",
        metavar="KEY=VALUE",
        help="override a config value, e.g. --set lidar.beams=720; repeat for several",
    ),
    obstacles: int | None = typer.Option(
        None, "--obstacles", metavar="N", help="random unmapped boxes (= --set random_obstacles=N)"
    ),
    people: int | None = typer.Option(
        None, "--people", metavar="N", help="random person-sized obstacles (= --set people=N)"
    ),
    kidnap_at: float | None = typer.Option(
        None,
        "--kidnap-at",
        metavar="T",
        help="teleport the robot at this robot time (= --set kidnap.at=T)",
    ),
    robots: int = typer.Option(
        1,
        "--robots",
        metavar="N",
        min=1,
        help="N robots in the world, each its own log and truth in DIR/robot_K (K from 0): robot "
        "K starts K/N of the way round the route, seed + K",
    ),
) -> None:
    """Simulate WORLD and write DIR/sim.mcap, DIR/ground_truth.tum, DIR/sim_config.yaml and
    DIR/obstacles.yaml (plus DIR/kidnap.yaml when the robot is kidnapped); with --robots N,
    the same in DIR/robot_K for each robot (random obstacles are then not offered: each robot's
    seed would place its own).

    ground_truth.tum is base_link in the map frame at every LiDAR scan, stamped with true
    time; a sensor clock offset (clock.offsets.*) shifts only that sensor's header stamps.
    obstacles.yaml lists the polygons of the obstacles the LiDAR saw that the world (hence a
    map of a run without them) does not have. An Ackermann robot drives the world's car route
    where it has one (office).

    3D worlds (terrain): sim.mcap (/points, /scan_tilted, /imu), LiDAR and base_link truth,
    labels.npz (per point: 0 ground, 1 obstacle) and occupancy.npz (true occupied voxels).
    """
    from surveyor.core.config import load_config
    from surveyor.core.errors import ConfigError
    from surveyor.sim.config import SimConfig
    from surveyor.sim.worlds import get_world

    with cli_errors():
        if world in WORLD_NAMES_3D:
            _check_3d_options(obstacles, people, kidnap_at, robots)
            return _run_3d(world, config, overrides, duration, seed, out)
        sets = list(overrides)
        for key, value in [
            ("duration", duration),
            ("random_obstacles", obstacles),
            ("people", people),
            ("kidnap.at", kidnap_at),
        ]:
            if value is not None:
                sets.append(f"{key}={value}")
        cfg = load_config(SimConfig, config, sets)
        if robots > 1 and (cfg.random_obstacles or cfg.people):
            raise ConfigError("--robots N: random obstacles would differ per robot; leave them out")
        w = get_world(world)
        out_folder(out).mkdir(parents=True, exist_ok=True)
        for k in range(robots):
            folder = out if robots == 1 else out / f"robot_{k}"
            _simulate_one(w.starting_at(k / robots), cfg, seed + k, folder)


def _check_3d_options(
    obstacles: int | None, people: int | None, kidnap_at: float | None, robots: int
) -> None:
    from surveyor.core.errors import ConfigError

    given = [
        name
        for name, value in [
            ("--obstacles", obstacles),
            ("--people", people),
            ("--kidnap-at", kidnap_at),
            ("--robots", None if robots == 1 else robots),
        ]
        if value is not None
    ]
    if given:
        raise ConfigError(f"{', '.join(given)}: not offered in the 3D worlds")


def _run_3d(
    world: str,
    config: Path | None,
    overrides: list[str],
    duration: float | None,
    seed: int,
    out: Path,
) -> None:
    from surveyor.cli.sim3d_cmd import run_terrain

    sets = list(overrides) + ([f"duration={duration}"] if duration is not None else [])
    run_terrain(world, config, sets, seed, out)


def _simulate_one(world: World, cfg: SimConfig, seed: int, folder: Path) -> None:
    """One robot's run: DIR/sim.mcap and the truth files beside it."""
    from surveyor.io.ros2_mcap_writer import Ros2McapWriter
    from surveyor.sim.simulate import simulate

    folder.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with (
        console.status(Text(f"simulating {world.name}...")),
        Ros2McapWriter(folder / "sim.mcap") as writer,
    ):
        result = simulate(world, cfg, seed=seed, sink=writer)
    elapsed = time.perf_counter() - started
    _write_outputs(result, folder)
    _summary(result, folder, elapsed)


def _flow_yaml(data: object) -> str:
    """YAML with short lists (points, poses) on one line."""
    import yaml

    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None)


def _write_outputs(result: SimResult, out: Path) -> None:
    import yaml

    from surveyor.io.tum import write_tum

    title = f"surveyor sim {result.world} --seed {result.seed}"
    write_tum(
        out / "ground_truth.tum",
        result.scan_truth,
        header=f"{title}: base_link in map, true time",
    )
    config = yaml.safe_dump(result.config.model_dump(mode="json"), sort_keys=False)
    (out / "sim_config.yaml").write_text(f"# {title}\n" + config)
    doc = {"world": result.world, "seed": result.seed} | result.obstacles.as_dict()
    head = f"# {title}: obstacles not in the world's walls, map frame (m, rad)\n"
    (out / "obstacles.yaml").write_text(head + _flow_yaml(doc))
    kidnap = out / "kidnap.yaml"
    if result.kidnap is not None:
        doc = result.kidnap.as_dict(result.config.clock.start_time)
        head = f"# {title}: the robot was teleported; stamp on the true clock (s), poses in map\n"
        kidnap.write_text(head + _flow_yaml(doc))
    elif kidnap.exists():  # a stale one from an earlier run into the same folder
        kidnap.unlink()


def print_run(
    title: str, counts: dict[str, int], duration: float, path_length: float, elapsed: float
) -> None:
    """A simulated log's topics (messages, rate) and its duration, path and speed."""
    from rich.table import Table

    table = Table(title=Text(title))
    table.add_column("topic")
    table.add_column("messages", justify="right")
    table.add_column("rate (Hz)", justify="right")
    for topic, n in sorted(counts.items()):
        rate = f"{(n - 1) / duration:.1f}" if duration > 0 and n > 1 else "-"
        table.add_row(Text(topic), str(n), rate)
    out_console.print(table)
    say(
        f"duration {duration:.1f} s, path {path_length:.1f} m, "
        f"simulated in {elapsed:.1f} s ({duration / max(elapsed, 1e-9):.0f}x real time)",
        out=out_console,
    )


def _summary(result: SimResult, out: Path, elapsed: float) -> None:
    title = f"{result.world} (seed {result.seed}, {result.config.robot.kind})"
    print_run(title, result.counts, result.duration, result.path_length, elapsed)
    if result.car_route:
        say("route: the world's car route (for Ackermann robots)", out=out_console)
    _print_extras(result)
    for w in result.warnings:
        say_prefixed("warning: ", w, "yellow")
    wrote = "ground_truth.tum, sim_config.yaml, obstacles.yaml"
    wrote += ", kidnap.yaml" if result.kidnap is not None else ""
    say(f"wrote {out / 'sim.mcap'}, {wrote}", out=out_console)


def _print_extras(result: SimResult) -> None:
    """The unmapped obstacles placed and the kidnap, if any."""
    placement = result.obstacles
    if placement.obstacles:
        say(placement.summary(), out=out_console)
        for o in placement.obstacles:
            say(
                f"  {o.kind} ({o.source}) at ({o.center[0]:.2f}, {o.center[1]:.2f}), "
                f"{o.size[0]:.2f} x {o.size[1]:.2f} m, yaw {o.yaw:.2f}",
                out=out_console,
            )
    k = result.kidnap
    if k is not None:
        b, a = k.before, k.after
        say(
            f"kidnapped at {k.time:.2f} s: ({b[0]:.2f}, {b[1]:.2f}, {b[2]:.2f}) -> "
            f"({a[0]:.2f}, {a[1]:.2f}, {a[2]:.2f}), {k.distance:.1f} m",
            out=out_console,
        )


def register(app: typer.Typer) -> None:
    app.command("sim", help="Simulate a robot in a 2D or 3D world; write MCAP + ground truth.")(sim)
