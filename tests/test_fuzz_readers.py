"""Mutation fuzzing of every reader (issue #19), bounded for CI: each input ends in a result or
a typed error, never another exception or a hang. ``make bench-fuzz`` runs the long version.

Then one regression test per bug the fuzzer found, on the smallest input that crashed it."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from surveyor.core.config import load_config
from surveyor.core.errors import ConfigError, InputError
from surveyor.io.carmen import CarmenReader
from surveyor.io.g2o import read_g2o
from surveyor.io.map_files import read_map, read_pgm
from surveyor.io.rover_dat import RoverDatReader
from surveyor.mapping.map_config import MapConfig
from surveyor.pipelines.log_source import LogSource
from tests.fuzz_seeds import TARGETS, ros2_bag
from tests.fuzz_support import fuzz, run_one

# Inputs per reader in CI: the whole file stays under a minute on one core (the log readers
# generate their deserializers per file: ~30 ms an input for bags, ~45 ms for a ROS 2 sqlite bag).
CI_INPUTS = {
    "ros1-bag": 200,
    "ros2-db3": 120,
    "ros2-metadata": 200,
    "mcap": 250,
    "map-config": 200,
    "odometry-config": 250,
}
DEFAULT_INPUTS = 400


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_seeds_are_valid_inputs(name: str, tmp_path: Path) -> None:
    target = TARGETS[name]
    seeds = target.seeds(tmp_path / "seeds")
    if target.setup is not None:
        target.setup(tmp_path)
    for data in seeds:
        outcome, err, _ = run_one(target, tmp_path / target.filename, data)
        assert outcome == "ok", f"{name} seed: {err!r}"


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_mutated_inputs_end_in_a_result_or_a_typed_error(name: str, tmp_path: Path) -> None:
    n = CI_INPUTS.get(name, DEFAULT_INPUTS)
    stats = fuzz(TARGETS[name], tmp_path, n, seed=19)
    assert stats.inputs == n
    found = [
        f"{f.kind} at {f.where}: {f.message} (input {f.data[:80]!r})"
        for f in stats.findings.values()
    ]
    assert stats.hangs == 0 and found == []
    assert stats.results + stats.typed_errors == n


# --- regressions: the smallest inputs that crashed a reader ------------------------------------


def _write(tmp_path: Path, name: str, data: bytes) -> Path:
    p = tmp_path / name
    p.write_bytes(data)
    return p


def test_g2o_with_every_record_skipped_is_an_input_error(tmp_path: Path) -> None:
    # IndexError in _chain_guess: an EDGE line set the dimension, then was skipped
    p = _write(tmp_path, "a.g2o", b"EDGE_SE2 0 1 1\n")
    with pytest.raises(InputError, match="all skipped"):
        read_g2o(p)


def test_g2o_id_beyond_int64_is_skipped(tmp_path: Path) -> None:
    # OverflowError when the ids became an int64 array
    big = b"99999999999999999999"
    text = b"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 " + big + b" 1 0 0\nFIX " + big + b"\n"
    g = read_g2o(_write(tmp_path, "a.g2o", text))
    assert g.ids.tolist() == [0]


@pytest.mark.parametrize(
    "data",
    [
        b"image: m.pgm\nresolution: \xff\n",  # UnicodeDecodeError
        b"image: m.pgm\nresolution: 2001-02-30\n",  # ValueError from the YAML timestamp
        b"[" * 1000,  # RecursionError in the YAML composer
    ],
    ids=["not-utf8", "bad-date", "deep-nesting"],
)
def test_unreadable_map_yaml_is_an_input_error(tmp_path: Path, data: bytes) -> None:
    with pytest.raises(InputError, match="cannot read map YAML"):
        read_map(_write(tmp_path, "m.yaml", data))


def test_map_yaml_negate_inf_is_an_input_error(tmp_path: Path) -> None:
    _write(tmp_path, "m.pgm", b"P5 1 1 255\n\x00")
    text = b"image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: .inf\n"
    with pytest.raises(InputError, match="bad map YAML value"):  # was OverflowError
        read_map(_write(tmp_path, "m.yaml", text))


@pytest.mark.parametrize(
    "pgm",
    [
        b"P2 2 1 255\n1 x\n",  # ValueError: int() of a raster token
        b"P5 1 1 65535\n\x00",  # ValueError: odd byte count for 16-bit samples
        b"P6 1 1 0\n\x00\x00\x00",  # pillow: maxval must be greater than 0 (ValueError)
    ],
    ids=["p2-token", "p5-16bit-odd", "ppm-maxval"],
)
def test_broken_pgm_is_an_input_error(tmp_path: Path, pgm: bytes) -> None:
    image = _write(tmp_path, "m.pgm", pgm)
    text = b"image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n"
    with pytest.raises(InputError):
        read_map(_write(tmp_path, "m.yaml", text))
    if pgm.startswith((b"P2", b"P5")):
        with pytest.raises(InputError):
            read_pgm(image)


@pytest.mark.parametrize(
    "data",
    [b"input:\n  echo: \xe9\n", b"input:\n  start: 2001-02-30\n", b"{" * 1000],
    ids=["not-utf8", "bad-date", "deep-nesting"],
)
def test_unreadable_config_yaml_is_a_config_error(tmp_path: Path, data: bytes) -> None:
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(MapConfig, _write(tmp_path, "c.yaml", data))


@pytest.mark.parametrize(
    ("old", "new"),
    [("name: /imu", "name: .inf"), ("- message_count: 4", "- message_count:")],
    ids=["topic-float", "count-null"],
)
def test_ros2_metadata_with_wrong_types_is_an_input_error(
    tmp_path: Path, old: str, new: str
) -> None:
    # TypeError in RosbagReader.topics: rosbags takes metadata.yaml values as written
    bag = ros2_bag(tmp_path)
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    assert old in text
    meta.write_text(text.replace(old, new, 1))
    with pytest.raises(InputError, match="cannot open"):
        LogSource(bag)


def test_carmen_stamp_beyond_ros_time_skips_its_line(tmp_path: Path) -> None:
    # a hang (12 s): at 1e20 s a float cannot tell 0.01 s apart, and the sensors layer's
    # 100 Hz virtual-IMU grid crawled across one rounding step of the stamp
    text = b"ODOM 0 0 0 0 0 0 10.0 host 10.0\nODOM 0.1 0 0 0 0 0 99999999999999999999 host 1\n"
    text += b"ODOM 0.2 0 0 0 0 0 10.2 host 10.2\n"
    target = TARGETS["carmen"]
    outcome, err, seconds = run_one(target, tmp_path / target.filename, text)
    assert outcome == "ok" and seconds < 1.0, err
    with CarmenReader(tmp_path / target.filename) as r:
        assert [m.stamp for _, m in r.messages()] == [10.0, 10.2]
        assert r.report.skipped == Counter({"ODOM timestamp out of range": 1})


def test_rover_stamp_beyond_ros_time_skips_its_line(tmp_path: Path) -> None:
    # the same guard as CARMEN's for the rover logs (a 1e24 s stamp on the 100 Hz grid)
    target = TARGETS["rover-dat"]
    lines = target.seeds(tmp_path)[0].split(b"\n")
    lines[1] = b"1" + b"0" * 30 + lines[1][lines[1].index(b" ") :]
    outcome, err, seconds = run_one(target, tmp_path / target.filename, b"\n".join(lines))
    assert outcome == "ok" and seconds < 1.0, err
    with RoverDatReader(tmp_path / target.filename) as r:
        assert sum(1 for t, _ in r.messages() if t == "/scan") == 2
        assert r.report.skipped == Counter({"rover line with a time stamp out of range": 1})
