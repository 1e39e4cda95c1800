"""``surveyor sim terrain -o DIR``: the 3D simulator's run and the files it writes.

DIR/sim.mcap (ROS 2 MCAP: /points, /scan_tilted, /imu, /tf_static); DIR/ground_truth.tum,
the spinning LiDAR in the world frame at each sweep stamp (the sweep's first firing);
DIR/ground_truth_base_link.tum, base_link at the same stamps; DIR/ground_truth_dense.tum, the
LiDAR at 100 Hz (truth at other instants of a sweep, e.g. its end); DIR/labels.npz, per-point
ground/obstacle labels, one array per /points message in log order (see
:mod:`surveyor.io.sim3d_files`); DIR/occupancy.npz, the true occupied voxels; and
DIR/sim_config.yaml.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

from rich.text import Text

from surveyor.cli.common import console, make_console, out_folder, say

if TYPE_CHECKING:
    from surveyor.sim.config3d import Sim3dConfig
    from surveyor.sim.simulate3d import Sim3dResult
    from surveyor.sim.terrain_world import TerrainWorld

# The built-in 3D worlds (surveyor.sim.terrain_layout.list_terrain_worlds()), named here so
# that `surveyor --help` need not import the simulator.
WORLD_NAMES_3D = ("terrain",)

out_console = make_console()


def run_terrain(
    world_name: str, config: Path | None, overrides: list[str], seed: int, out: Path
) -> None:
    """Simulate a 3D world into ``out`` and print the summary."""
    from surveyor.core.config import load_config
    from surveyor.io.ros2_mcap_writer import Ros2McapWriter
    from surveyor.sim.config3d import Sim3dConfig
    from surveyor.sim.simulate3d import simulate3d
    from surveyor.sim.terrain_layout import get_terrain_world

    cfg = load_config(Sim3dConfig, config, overrides)
    world = get_terrain_world(world_name)
    out_folder(out).mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with (
        console.status(Text(f"simulating {world.name}...")),
        Ros2McapWriter(out / "sim.mcap") as writer,
    ):
        result = simulate3d(world, cfg, seed=seed, sink=writer)
    elapsed = time.perf_counter() - started
    occupied = _write_outputs(result, world, cfg, out)
    _summary(result, out, elapsed, occupied)


def _write_outputs(result: Sim3dResult, world: TerrainWorld, cfg: Sim3dConfig, out: Path) -> int:
    """The truth files; returns the number of true occupied voxels."""
    import numpy as np
    import yaml

    from surveyor.io.sim3d_files import TrueOccupancy, write_labels, write_occupancy
    from surveyor.io.tum import write_tum
    from surveyor.sim.occupancy3d import surface_voxels
    from surveyor.sim.simulate3d import lidar_trajectory

    title = f"surveyor sim {result.world} --seed {result.seed}"
    write_tum(
        out / "ground_truth.tum",
        result.lidar_truth,
        header=f"{title}: {cfg.lidar.frame_id} in the world frame at each sweep stamp, true time",
    )
    write_tum(
        out / "ground_truth_base_link.tum",
        result.base_truth,
        header=f"{title}: base_link in the world frame at each sweep stamp, true time",
    )
    write_tum(
        out / "ground_truth_dense.tum",
        lidar_trajectory(result.motion, cfg),
        header=f"{title}: {cfg.lidar.frame_id} in the world frame at 100 Hz, true time",
    )
    write_labels(out / "labels.npz", result.lidar_truth.stamps, result.labels)
    lo, hi = world.bounds
    keys = surface_voxels(world, cfg.occupancy_resolution)
    occ = TrueOccupancy(cfg.occupancy_resolution, keys, result.observed_keys, np.array([lo, hi]))
    write_occupancy(out / "occupancy.npz", occ)
    config = yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False)
    (out / "sim_config.yaml").write_text(f"# {title}\n" + config)
    return len(keys)


def _summary(result: Sim3dResult, out: Path, elapsed: float, occupied: int) -> None:
    from surveyor.cli.sim_cmd import print_run

    title = f"{result.world} (seed {result.seed}, 3D)"
    print_run(title, dict(result.counts), result.duration, result.path_length, elapsed)
    sweeps = len(result.labels)
    per = result.points / max(sweeps, 1)
    ground = result.ground_points / max(result.points, 1)
    say(
        f"{sweeps} sweeps, {per:.0f} points each, {100 * ground:.0f} % ground; "
        f"{occupied} true occupied voxels, {len(result.observed_keys)} observed "
        f"({result.config.occupancy_resolution:g} m)",
        out=out_console,
    )
    wrote = "ground_truth.tum, ground_truth_base_link.tum, ground_truth_dense.tum, labels.npz, "
    wrote += "occupancy.npz, "
    say(f"wrote {out / 'sim.mcap'}, {wrote}sim_config.yaml", out=out_console)
