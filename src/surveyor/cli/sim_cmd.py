"""``surveyor sim WORLD -o DIR``: simulate a robot and write a ROS 2 MCAP log with ground truth."""

from __future__ import annotations

import time
from pathlib import Path

import typer
import yaml
from rich.console import Console
from rich.table import Table
from rich.text import Text

from surveyor.cli.common import cli_errors, console, say, say_prefixed
from surveyor.core.config import load_config
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.io.tum import write_tum
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world, list_worlds

out_console = Console()


def sim(
    world: str = typer.Argument(..., help=f"built-in world: {', '.join(list_worlds())}"),
    out: Path = typer.Option(..., "-o", "--out", help="output folder"),
    seed: int = typer.Option(0, "--seed", help="random seed: same seed, same log"),
    duration: float | None = typer.Option(
        None, "--duration", help="robot time (s); default: the world's route once"
    ),
    config: Path | None = typer.Option(None, "--config", help="YAML with SimConfig sections"),
    overrides: list[str] = typer.Option(
        [], "--set", help="override a config value, e.g. --set lidar.beams=720"
    ),
) -> None:
    """Simulate WORLD and write DIR/sim.mcap, DIR/ground_truth.tum and DIR/sim_config.yaml.

    ground_truth.tum is base_link in the map frame at every LiDAR scan, stamped with true
    time; a sensor clock offset (clock.offsets.*) shifts only that sensor's header stamps.
    """
    with cli_errors():
        sets = list(overrides) + ([f"duration={duration}"] if duration is not None else [])
        cfg = load_config(SimConfig, config, sets)
        w = get_world(world)
        out.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        with (
            console.status(Text(f"simulating {w.name}...")),
            Ros2McapWriter(out / "sim.mcap") as writer,
        ):
            result = simulate(w, cfg, seed=seed, sink=writer)
        elapsed = time.perf_counter() - started
        write_tum(
            out / "ground_truth.tum",
            result.scan_truth,
            header=f"surveyor sim {w.name} --seed {seed}: base_link in map, true time",
        )
        text = f"# surveyor sim {w.name} --seed {seed}\n"
        text += yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)
        (out / "sim_config.yaml").write_text(text)
    _summary(result, out, elapsed)


def _summary(result: SimResult, out: Path, elapsed: float) -> None:
    table = Table(title=Text(f"{result.world} (seed {result.seed}, {result.config.robot.kind})"))
    table.add_column("topic")
    table.add_column("messages", justify="right")
    table.add_column("rate (Hz)", justify="right")
    for topic, n in sorted(result.counts.items()):
        rate = f"{(n - 1) / result.duration:.1f}" if result.duration > 0 and n > 1 else "-"
        table.add_row(Text(topic), str(n), rate)
    out_console.print(table)
    say(
        f"duration {result.duration:.1f} s, path {result.path_length:.1f} m, "
        f"simulated in {elapsed:.1f} s ({result.duration / max(elapsed, 1e-9):.0f}x real time)",
        out=out_console,
    )
    for w in result.warnings:
        say_prefixed("warning: ", w, "yellow")
    say(f"wrote {out / 'sim.mcap'}, ground_truth.tum, sim_config.yaml", out=out_console)


def register(app: typer.Typer) -> None:
    app.command("sim", help="Simulate a robot in a 2D world; write MCAP + ground truth.")(sim)
