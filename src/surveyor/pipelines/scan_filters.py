"""The point filters a job runs on each scan: from the configuration, or from a YAML file that
is re-read whenever it changes during the run (``sensors.filters_file``).

:class:`LiveFilterChain` follows its file (seed 000 §4.2.3: "the elliptical component can be
modified during execution ... without a separate build") and takes ``update()`` calls; a bad
edit is reported and the last good chain stays in force. Reading the file is I/O, so it lives
here with the jobs; the filters themselves are :mod:`surveyor.sensors.filter_chain`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from pydantic import ValidationError

from surveyor.core.config import load_config
from surveyor.core.errors import ConfigError
from surveyor.core.messages import LaserScan
from surveyor.sensors.filter_chain import FilterChain, FilterChainOptions, FilterResult
from surveyor.sensors.sensor_pipeline import SensorOptions


def filter_chain_from_yaml(path: str | Path, section: str | None = None) -> FilterChain:
    """The chain a YAML file (or its dotted ``section``) describes."""
    return FilterChain(load_filter_chain_options(path, section))


def load_filter_chain_options(path: str | Path, section: str | None = None) -> FilterChainOptions:
    """Options from a YAML file, or from the dotted ``section`` (``sensors.filters``) of one."""
    if section is None:
        try:
            return load_config(FilterChainOptions, path)
        except ConfigError as e:
            msg = str(e)
            raise ConfigError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from e
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: cannot read config: {e}") from e
    for part in section.split("."):
        if not isinstance(data, dict) or part not in data:
            raise ConfigError(f"{path}: no section {section!r}")
        data = data[part]
    if isinstance(data, list):  # a bare list of filters is accepted under a section
        data = {"filters": data}
    try:
        return FilterChainOptions.model_validate(data or {})
    except ValidationError as e:
        first = e.errors()[0]
        loc = ".".join(str(p) for p in first["loc"])
        raise ConfigError(f"{path}: config value {section}.{loc}: {first['msg']}") from e


def scan_filter(opt: SensorOptions) -> FilterChain | LiveFilterChain | None:
    """None when no filter is configured."""
    if opt.filters_file:
        return LiveFilterChain(opt.filters_file)
    return FilterChain(opt.filters) if opt.filters.filters else None


class LiveFilterChain:
    """A :class:`FilterChain` that follows its YAML file while a run is live.

    At most every ``check_interval`` seconds, ``apply`` (or ``poll``) compares the file's
    modification time and size with those last loaded — one ``stat`` call — and re-reads it when
    they differ. ``update()`` swaps in options given by an API call. A file or options that do
    not validate leave the last good chain in force; the error is kept in ``last_error`` and
    counted in ``errors``, never raised. The first load must succeed (it raises ``ConfigError``).
    """

    def __init__(
        self,
        path: str | Path,
        section: str | None = None,
        check_interval: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(path)
        self.section = section
        self.check_interval = check_interval
        self._clock = clock
        self.version = 0  # bumped by every successful (re)load or update
        self.errors = 0
        self.last_error: str | None = None
        self._signature = self._stat()
        self._chain = filter_chain_from_yaml(self.path, section)
        self._next_check = clock() + check_interval

    @property
    def chain(self) -> FilterChain:
        return self._chain

    @property
    def options(self) -> FilterChainOptions:
        return self._chain.options

    def _stat(self) -> tuple[int, int] | None:
        try:
            st = self.path.stat()
        except OSError:
            return None
        return st.st_mtime_ns, st.st_size

    def poll(self, force: bool = False) -> bool:
        """Reload if the file changed; True if so. The file is checked at most every
        ``check_interval`` seconds, or now with ``force``."""
        now = self._clock()
        if not force and now < self._next_check:
            return False
        self._next_check = now + self.check_interval
        sig = self._stat()
        if sig == self._signature:
            return False
        self._signature = sig
        if sig is None:
            self._fail(f"{self.path}: file disappeared; keeping the last good filter chain")
            return False
        try:
            chain = filter_chain_from_yaml(self.path, self.section)
        except ConfigError as e:
            self._fail(f"{e}; keeping the last good filter chain")
            return False
        self._swap(chain)
        return True

    def update(self, options: FilterChainOptions | dict[str, Any] | Sequence[Any]) -> bool:
        """Use these options from now on (until the file changes again); False if invalid."""
        try:
            if isinstance(options, FilterChainOptions):
                opts = FilterChainOptions.model_validate(options.model_dump())
            elif isinstance(options, dict):
                opts = FilterChainOptions.model_validate(options)
            else:
                opts = FilterChainOptions.model_validate({"filters": list(options)})
        except ValidationError as e:
            first = e.errors()[0]
            loc = ".".join(str(p) for p in first["loc"])
            self._fail(f"update rejected: {loc}: {first['msg']}; keeping the last good chain")
            return False
        self._swap(FilterChain(opts))
        return True

    def apply(
        self, points: NDArray[np.floating], intensities: NDArray[np.floating] | None = None
    ) -> FilterResult:
        self.poll()
        return self._chain.apply(points, intensities)

    def apply_scan(self, scan: LaserScan) -> FilterResult:
        self.poll()
        return self._chain.apply_scan(scan)

    def _swap(self, chain: FilterChain) -> None:
        self._chain = chain  # one reference assignment: a concurrent apply sees old or new
        self.version += 1
        self.last_error = None

    def _fail(self, message: str) -> None:
        self.errors += 1
        self.last_error = message
