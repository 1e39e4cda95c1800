"""Writing a job's products into its output folder, the same way for every job: trajectories
(TUM), occupancy maps (map_server PGM + YAML, a PNG for eyes), the configuration as used, and
``report.json``. The report is written last, so its presence says the run completed."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from surveyor.core.config import dump_config
from surveyor.core.errors import InputError
from surveyor.core.trajectory import Trajectory
from surveyor.io.map_files import OccupancyMap, write_map, write_png
from surveyor.io.state_file import write_arrays
from surveyor.io.tum import write_tum
from surveyor.mapping.probability_grid import ProbabilityGrid


class Products:
    """One job's output folder, made when the first product is written (a run that fails
    before leaves no empty folder); ``written`` lists what was written, in order."""

    def __init__(self, out_dir: str | Path) -> None:
        self.dir = Path(out_dir)
        if self.dir.exists() and not self.dir.is_dir():
            raise InputError(str(self.dir), "the output path is a file, not a folder")
        self.written: list[Path] = []

    def path(self, name: str) -> Path:
        """Where product ``name`` goes (the folder is made if needed)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        return self.dir / name

    def _done(self, name: str) -> Path:
        p = self.dir / name
        self.written.append(p)
        return p

    def config(self, cfg: BaseModel, name: str = "config.yaml") -> Path:
        dump_config(cfg, self.path(name))
        return self._done(name)

    def trajectory(self, traj: Trajectory, name: str, header: str | None = None) -> Path:
        """``NAME`` in TUM; ``header`` lines are written as ``#`` comments."""
        write_tum(self.path(name), traj, header=header)
        return self._done(name)

    def record(self, name: str) -> Path:
        """Note a product another writer has written at :meth:`path` ``(name)``."""
        return self._done(name)

    def occupancy(self, grid: ProbabilityGrid, png: bool = True, name: str = "map") -> Path:
        """``NAME.yaml`` + ``NAME.pgm`` (trinary, as map_server reads it) and, with ``png``, a
        greyscale ``NAME.png`` of the probabilities."""
        occ = OccupancyMap(
            grid.probabilities(unknown=float("nan")),
            grid.resolution,
            (float(grid.origin[0]), float(grid.origin[1]), 0.0),
        )
        write_map(occ, self.path(f"{name}.yaml"))
        self._done(f"{name}.yaml")
        if png:
            write_png(occ, self.path(f"{name}.png"), mode="scale")
            self._done(f"{name}.png")
        return self.path(f"{name}.yaml")

    def arrays(self, arrays: dict[str, Any], name: str) -> Path:
        """An array archive (the saved state), written atomically."""
        write_arrays(self.path(name), arrays)
        return self._done(name)

    def report(
        self, report: dict[str, Any], name: str = "report.json", newline: bool = False
    ) -> Path:
        """Written to a temporary name and renamed, so a reader never sees half a report;
        ``newline`` ends the file with one."""
        tmp = self.path(name + ".tmp")
        text = json.dumps(report, indent=2, default=_json_default)
        tmp.write_text(text + "\n" if newline else text)
        os.replace(tmp, self.path(name))
        return self._done(name)


def _json_default(value: object) -> object:
    if hasattr(value, "tolist"):
        return value.tolist()  # numpy scalars and arrays
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")
