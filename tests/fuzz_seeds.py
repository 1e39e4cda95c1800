"""The readers the fuzzer covers (``tests/fuzz_support.py``): per reader, small valid seed
inputs built in code and the public entry point the CLI uses on such a file."""

from __future__ import annotations

import dataclasses
import gzip
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from surveyor.core.config import load_config
from surveyor.core.messages import Imu, LaserScan, Odometry, TransformStamped
from surveyor.io.g2o import read_g2o
from surveyor.io.map_files import read_map
from surveyor.io.relations_file import read_relations
from surveyor.io.ros2_mcap_writer import Ros2McapWriter, to_ros2
from surveyor.io.sdf_world import read_sdf_world
from surveyor.io.tum import read_kitti, read_tum
from surveyor.mapping.map_config import MapConfig
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.pipelines.log_source import LogSource
from surveyor.sensors.sensor_pipeline import SensorOptions
from surveyor.sim.config import SimConfig
from tests.fuzz_support import Target

_ROS1 = get_typestore(Stores.ROS1_NOETIC)
_ROS1.register(
    get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
)


# --- logs -------------------------------------------------------------------------------------


def _messages() -> list[tuple[str, object]]:
    """A tiny log: a static transform, then scans, odometry and IMU over half a second."""
    out: list[tuple[str, object]] = []
    q0 = np.array([0.0, 0.0, 0.0, 1.0])
    tf = TransformStamped(10.0, "base_link", "laser", np.array([0.1, 0, 0]), q0, static=True)
    out.append(("/tf_static", [tf]))
    for k in range(4):
        t = 10.0 + 0.1 * k
        ranges = np.array([1.0 + 0.1 * k, 2.0, np.inf, 3.0, 0.5, 4.0], dtype=np.float32)
        out.append(("/scan", LaserScan(t, "laser", -1.0, 0.4, ranges, 0.1, 30.0)))
        pos = np.array([0.05 * k, 0.0, 0.0])
        q = np.array([0.0, 0.0, np.sin(0.01 * k), np.cos(0.01 * k)])
        out.append(("/odom", Odometry(t, "odom", "base_link", pos, q, np.array([0.5, 0, 0]))))
        out.append(
            ("/imu", Imu(t + 0.01, "base_link", np.array([0, 0, 0.1]), np.array([0, 0, 9.8])))
        )
    return out


def _mcap_seeds(folder: Path) -> list[bytes]:
    folder.mkdir(parents=True, exist_ok=True)
    seeds = []
    for comp in ("none", "lz4"):
        p = folder / f"seed_{comp}.mcap"
        with Ros2McapWriter(p, compression=comp, chunk_size=512) as w:
            for topic, msg in _messages():
                w.write(topic, msg)  # type: ignore[arg-type]
        seeds.append(p.read_bytes())
    return seeds


def _as_ros1(obj: object) -> object:
    """A ROS 2 message object as the ROS 1 type of the same name (headers get a ``seq``)."""
    if isinstance(obj, list):
        return [_as_ros1(x) for x in obj]
    name = getattr(obj, "__msgtype__", None)
    if name is None or name == "builtin_interfaces/msg/Time":
        return obj
    kw = {f.name: _as_ros1(getattr(obj, f.name)) for f in dataclasses.fields(obj)}  # type: ignore[arg-type]
    if name == "std_msgs/msg/Header":
        kw["seq"] = 0
    return _ROS1.types[name](**kw)


def _ros1_seeds(folder: Path) -> list[bytes]:
    """The same log as a ROS 1 bag (uncompressed and bz2 chunks)."""
    folder.mkdir(parents=True, exist_ok=True)
    seeds = []
    for comp in (None, "BZ2"):
        p = folder / f"seed_{comp}.bag"
        w = Writer1(p)
        if comp:
            w.set_compression(Writer1.CompressionFormat.BZ2)
        w.chunk_threshold = 600
        conns: dict[str, object] = {}
        with w:
            for topic, msg in _messages():
                typename, obj = to_ros2(msg)  # type: ignore[arg-type]
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, typename, typestore=_ROS1)
                raw = _ROS1.serialize_ros1(_as_ros1(obj), typename)
                stamp = msg[0].stamp if isinstance(msg, list) else msg.stamp  # type: ignore[attr-defined]
                w.write(conns[topic], int(stamp * 1e9), raw)  # type: ignore[arg-type]
        seeds.append(p.read_bytes())
    return seeds


def ros2_bag(folder: Path) -> Path:
    """The log as a ROS 2 bag folder (sqlite3 storage): ``metadata.yaml`` and one ``.db3``."""
    bag = folder / "ros2bag"
    if bag.exists():
        return bag
    folder.mkdir(parents=True, exist_ok=True)
    ros2 = get_typestore(Stores.ROS2_HUMBLE)
    conns: dict[str, object] = {}
    with Writer2(bag, version=8) as w:
        for topic, msg in _messages():
            typename, obj = to_ros2(msg)  # type: ignore[arg-type]
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typename, typestore=ros2)
            stamp = msg[0].stamp if isinstance(msg, list) else msg.stamp  # type: ignore[attr-defined]
            w.write(conns[topic], int(stamp * 1e9), bytes(ros2.serialize_cdr(obj, typename)))  # type: ignore[arg-type]
    return bag


def _ros2_metadata_seeds(folder: Path) -> list[bytes]:
    return [(ros2_bag(folder) / "metadata.yaml").read_bytes()]


def _ros2_db3_seeds(folder: Path) -> list[bytes]:
    return [(ros2_bag(folder) / "ros2bag.db3").read_bytes()]


def _ros2_side(folder: Path) -> None:
    """Copy the seed bag to ``folder/bag`` (the fuzzer then overwrites one of its files)."""
    src = ros2_bag(folder / "seeds")
    (folder / "bag").mkdir(exist_ok=True)
    for p in src.iterdir():
        (folder / "bag" / p.name).write_bytes(p.read_bytes())


def run_log(path: Path) -> None:
    """What ``surveyor map``/``localize`` do with a log: open it, stream every supported topic
    through the sensors layer, read the report."""
    with LogSource(path) as src:
        topics = [n for n, k in src.kinds.items() if k]
        for _ in src.stream(SensorOptions(), topics):
            pass
        _ = src.read_report.summary(), src.sensor_report


def _carmen_seeds(_folder: Path) -> list[bytes]:
    lines = [
        "# CARMEN Logfile",
        "PARAM robot_frontlaser_offset 0.25 nohost 0",
        "PARAM robot_front_laser_max 50 nohost 0",
        "PARAM laser_front_laser_fov 180 nohost 0",
        "ODOM 0 0 0 0.5 0.1 0 10.0 host 10.001",
        "FLASER 5 1.0 2.0 3.0 4.0 5.0 1.0 2.0 0.5 1.1 2.1 0.6 10.1 host 10.101",
        "NEFF 12.5",
        "ODOM 0.1 0 0 0 0 0 10.2 host 10.201",
        "TRUEPOS 1 2 0.5 1.1 2.1 0.6 10.25 host 10.3",
        "ROBOTLASER1 0 -1.5 3.0 0.75 30.0 0.01 0 5 1.0 2.0 3.0 4.0 5.0 5 9 8 7 6 5 "
        "0.3 0.0 0.1 0.0 0.0 0.1 0.3 0.1 0.5 0.2 0.4 10.3 host 10.301",
        "RAWLASER1 0 -1.5 3.0 0.75 30.0 0.01 0 3 1.5 2.5 3.5 0 10.35 host 10.351",
        "RLASER 3 1.5 2.5 3.5 10.36 host 10.361",
        "SYNC 1 2 3",
        "ODOM 0.2 0 0 0 0 0 10.4 host 10.401",
    ]
    return ["\n".join(lines).encode() + b"\n", "\n".join(lines[3:8]).encode()]


def _carmen_gz_seeds(folder: Path) -> list[bytes]:
    return [gzip.compress(s, mtime=0) for s in _carmen_seeds(folder)]


def _rover_seeds(_folder: Path) -> list[bytes]:
    rows = []
    for k in range(3):
        tok = [str(1_000_000 + 100_000 * k), "0", str(10 * k), str(12 * k)] + ["0"] * 20
        tok += [str(500 + (i * 7 + k) % 3000) for i in range(682)] + ["0"]
        rows.append(" ".join(tok))
    return ["\n".join(rows).encode() + b"\n"]


# --- text files -----------------------------------------------------------------------------


def _g2o_seeds(_folder: Path) -> list[bytes]:
    info2 = "500 0 0 500 0 2000"
    two = [
        "VERTEX_SE2 0 0 0 0",
        "VERTEX_SE2 1 1.0 0.0 0.1",
        "VERTEX_SE2 2 2.0 0.1 0.2",
        f"EDGE_SE2 0 1 1.0 0.0 0.1 {info2}",
        f"EDGE_SE2 1 2 1.0 0.1 0.1 {info2}",
        f"EDGE_SE2 2 0 -2.0 -0.1 -0.2 {info2}",
        "FIX 0",
    ]
    edges_only = [line for line in two if line.startswith("EDGE")]
    info3 = " ".join("100" if i in (0, 6, 11, 15, 18, 20) else "0" for i in range(21))
    three = [
        "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1",
        "VERTEX_SE3:QUAT 1 1 0 0 0 0 0.0998 0.995",
        f"EDGE_SE3:QUAT 0 1 1 0 0 0 0 0.0998 0.995 {info3}",
        f"EDGE_SE3:QUAT 1 0 -1 0 0 0 0 -0.0998 0.995 {info3}",
    ]
    return [("\n".join(s) + "\n").encode() for s in (two, edges_only, three)]


def _tum_seeds(_folder: Path) -> list[bytes]:
    rows = ["# timestamp tx ty tz qx qy qz qw"]
    rows += [f"{10 + 0.1 * k:.6f} {0.1 * k} 0.0 0.0 0 0 {0.05 * k} 1" for k in range(5)]
    return ["\n".join(rows).encode() + b"\n"]


def _relations_seeds(_folder: Path) -> list[bytes]:
    rows = [f"{10 + k}.5 {11 + k}.5 0.5 0.01 0 0 0 0.05" for k in range(4)]
    return ["\n".join(rows).encode() + b"\n"]


def _kitti_seeds(_folder: Path) -> list[bytes]:
    rows = [f"1 0 0 {0.1 * k} 0 1 0 0 0 0 1 {0.2 * k}" for k in range(4)]
    return ["\n".join(rows).encode() + b"\n"]


# --- maps and configs -----------------------------------------------------------------------

_MAP_YAML = (
    "image: fuzz.pgm\nresolution: 0.05\norigin: [-1.0, -2.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
)


def _pgm_seeds(_folder: Path) -> list[bytes]:
    px = bytes([0, 254, 205, 254, 0, 100, 254, 254, 0, 205, 205, 0])
    p5 = b"P5\n# made by the fuzzer\n4 3\n255\n" + px
    p2 = b"P2\n4 3\n255\n" + " ".join(str(v) for v in px).encode() + b"\n"
    p5_16 = b"P5 2 2 65535\n" + bytes([0, 0, 255, 255, 0, 255, 128, 0])
    return [p5, p2, p5_16]


def _write_pgm_side(folder: Path) -> None:
    (folder / "fuzz.pgm").write_bytes(_pgm_seeds(folder)[0])


def _write_yaml_side(folder: Path) -> None:
    (folder / "map.yaml").write_text(_MAP_YAML)


def _config_seeds(name: str) -> list[bytes]:
    return [resources.files("surveyor.configs").joinpath(name).read_bytes()]


def _sim_seeds(_folder: Path) -> list[bytes]:
    dumped = yaml.safe_dump(SimConfig().model_dump(mode="json"), sort_keys=False)
    return [dumped.encode(), b"duration: 5\nrobot:\n  kind: diff_drive\n"]


_SDF = """<?xml version="1.0"?>
<sdf version="1.6"><world name="w">
  <model name="ground_plane"><static>true</static><link name="l"><collision name="c">
    <geometry><plane><normal>0 0 1</normal><size>10 10</size></plane></geometry>
  </collision></link></model>
  <model name="unit_cylinder_1"><static>true</static><pose>-1.5 2.25 0.5 0 0 0</pose>
    <link name="link"><collision name="collision"><geometry><cylinder><radius>0.075</radius>
    <length>1</length></cylinder></geometry></collision></link></model>
  <model name="box"><pose>1 2 0.5 0 0 0.3</pose><link name="link"><pose>0.1 0 0 0 0 0</pose>
    <collision name="c"><geometry><box><size>1 0.5 1</size></box></geometry></collision>
  </link></model>
  <state world_name="w"><model name="unit_cylinder_1"><pose>-1.5 2.25 0.5 0 0 0</pose></model>
  </state>
</world></sdf>
"""


def _sdf_seeds(_folder: Path) -> list[bytes]:
    return [_SDF.encode()]


_LOG = "`LogSource.stream`"
TARGETS: dict[str, Target] = {
    t.name: t
    for t in (
        Target("ros1-bag", "fuzz.bag", _ros1_seeds, run_log, entry=_LOG),
        Target("mcap", "fuzz.mcap", _mcap_seeds, run_log, entry=_LOG),
        Target("ros2-metadata", "bag/metadata.yaml", _ros2_metadata_seeds,
               lambda p: run_log(p.parent), _ros2_side, text=True,
               entry=_LOG + " (ROS 2 bag folder, metadata.yaml mutated)"),
        Target("ros2-db3", "bag/ros2bag.db3", _ros2_db3_seeds, lambda p: run_log(p.parent),
               _ros2_side, entry=_LOG + " (ROS 2 bag folder, .db3 mutated)"),
        Target("carmen-gz", "fuzz.log.gz", _carmen_gz_seeds, run_log, entry=_LOG + " (gzip'd)"),
        Target("carmen", "fuzz.log", _carmen_seeds, run_log, text=True, entry=_LOG),
        Target("rover-dat", "fuzz.dat", _rover_seeds, run_log, text=True, entry=_LOG),
        Target("g2o", "fuzz.g2o", _g2o_seeds, read_g2o, text=True, entry="`read_g2o`"),
        Target("tum", "fuzz.tum", _tum_seeds, read_tum, text=True, entry="`read_tum`"),
        Target("kitti", "fuzz.txt", _kitti_seeds, read_kitti, text=True, entry="`read_kitti`"),
        Target("relations", "fuzz.relations", _relations_seeds, read_relations, text=True,
               entry="`read_relations`"),
        Target("map-yaml", "fuzz.yaml", lambda _f: [_MAP_YAML.encode()], read_map,
               _write_pgm_side, text=True, entry="`read_map` (YAML)"),
        Target("map-pgm", "fuzz.pgm", _pgm_seeds, lambda p: read_map(p.parent / "map.yaml"),
               _write_yaml_side, entry="`read_map` (PGM image)"),
        Target("map-config", "fuzz.yaml", lambda _f: _config_seeds("default.yaml"),
               lambda p: load_config(MapConfig, p), text=True,
               entry="`load_config(MapConfig)` on default.yaml"),
        Target("odometry-config", "fuzz.yaml", lambda _f: _config_seeds("odometry.yaml"),
               lambda p: load_config(FusionConfig, p), text=True,
               entry="`load_config(FusionConfig)` on odometry.yaml"),
        Target("sim-config", "fuzz.yaml", _sim_seeds, lambda p: load_config(SimConfig, p),
               text=True, entry="`load_config(SimConfig)`"),
        Target("sdf-world", "fuzz.world", _sdf_seeds, read_sdf_world, text=True,
               entry="`read_sdf_world`"),
    )
}  # fmt: skip
