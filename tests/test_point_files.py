from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from surveyor.core.errors import InputError
from surveyor.io.kitti_files import read_kitti_bin, read_kitti_poses, read_kitti_sequence
from surveyor.io.lzf import lzf_decompress
from surveyor.io.pcd_files import read_pcd, write_pcd
from surveyor.io.ply_files import read_ply, write_ply
from tests.conftest import need

f32 = st.floats(width=32, allow_nan=True, allow_infinity=True)
xyz = hnp.arrays(np.float32, hnp.array_shapes(min_dims=2, max_dims=2, max_side=40), elements=f32)
settings_ = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _cloud(a: np.ndarray) -> np.ndarray:
    """Any drawn array as (N, 3)."""
    flat = a.reshape(-1)
    n = len(flat) // 3
    return flat[: 3 * n].reshape(n, 3)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True))


@settings_
@given(xyz, st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian"]), st.data())
def test_ply_round_trip(tmp_path: Path, arr, fmt, data) -> None:
    pts = _cloud(arr)
    n = len(pts)
    fields = {
        "intensity": data.draw(hnp.arrays(np.float32, n, elements=f32)),
        "ring": data.draw(hnp.arrays(np.uint16, n)),
        "t": data.draw(hnp.arrays(np.float64, n, elements=st.floats(-1e9, 1e9))),
        "label": data.draw(hnp.arrays(np.int8, n)),
    }
    path = tmp_path / "c.ply"
    write_ply(path, pts, fields, fmt=fmt)
    back = read_ply(path)
    assert back.points.dtype == np.float32 and _same(back.points, pts)
    assert set(back.fields) == set(fields)
    for k, v in fields.items():
        assert back.fields[k].dtype == v.dtype and _same(back.fields[k], v), k


@settings_
@given(xyz, st.sampled_from(["ascii", "binary"]), st.data())
def test_pcd_round_trip(tmp_path: Path, arr, data_kind, data) -> None:
    pts = _cloud(arr)
    n = len(pts)
    fields = {
        "intensity": data.draw(hnp.arrays(np.float32, n, elements=f32)),
        "ring": data.draw(hnp.arrays(np.uint16, n)),
        "normal": data.draw(hnp.arrays(np.float64, (n, 3), elements=st.floats(-1e6, 1e6))),
        "label": data.draw(hnp.arrays(np.int32, n)),
    }
    path = tmp_path / "c.pcd"
    write_pcd(path, pts, fields, data=data_kind)
    back = read_pcd(path)
    assert back.points.dtype == np.float32 and _same(back.points, pts)
    for k, v in fields.items():
        assert back.fields[k].dtype == v.dtype and _same(back.fields[k], v), k


def _lzf_compress(raw: bytes) -> bytes:
    """A small LZF compressor (greedy, 3-byte matches) to make binary_compressed test files."""
    out, lit, i, seen = bytearray(), bytearray(), 0, {}

    def flush() -> None:
        for k in range(0, len(lit), 32):
            chunk = lit[k : k + 32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
        lit.clear()

    while i < len(raw):
        key = raw[i : i + 3]
        j = seen.get(key, -1)
        seen[key] = i
        if len(key) == 3 and j >= 0 and i - j - 1 < 8192:
            length = 3
            while i + length < len(raw) and raw[j + length] == raw[i + length] and length < 264:
                length += 1
            flush()
            off, ln = i - j - 1, length - 2
            if ln < 7:
                out += bytes([(ln << 5) | (off >> 8), off & 255])
            else:
                out += bytes([(7 << 5) | (off >> 8), ln - 7, off & 255])
            i += length
        else:
            lit.append(raw[i])
            i += 1
    flush()
    return bytes(out)


def test_lzf_decoder_reads_back_runs_and_overlaps() -> None:
    raw = b"abcabcabcabc" * 50 + bytes(range(256)) + b"\x00" * 300
    comp = _lzf_compress(raw)
    assert len(comp) < len(raw)
    assert lzf_decompress(comp, len(raw)) == raw
    with pytest.raises(ValueError):
        lzf_decompress(comp[:-5], len(raw))
    with pytest.raises(ValueError):
        lzf_decompress(bytes([0xE0, 0x10, 0x05]), 100)  # a reference before the start


def test_pcd_binary_compressed(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    n = 500
    pts = rng.normal(size=(n, 3)).astype(np.float32)
    pts[::9] = np.nan
    inten = (rng.integers(0, 4, n)).astype(np.float32)
    cols = b"".join(np.ascontiguousarray(c).tobytes() for c in (*pts.T, inten))
    comp = _lzf_compress(cols)
    header = (
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
        f"COUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
        "DATA binary_compressed\n"
    ).encode()
    path = tmp_path / "c.pcd"
    sizes = np.array([len(comp), len(cols)], dtype="<u4").tobytes()
    path.write_bytes(header + sizes + comp)
    back = read_pcd(path)
    assert _same(back.points, pts) and _same(back.fields["intensity"], inten)
    path.write_bytes(header + sizes + comp[: len(comp) // 2])
    with pytest.raises(InputError, match="c.pcd"):
        read_pcd(path)


def test_real_ply_files(data_dir: Path) -> None:
    for name in ("source.ply", "target.ply"):
        d = read_ply(need(data_dir / "3d" / "registration" / name))
        assert d.points.shape[1] == 3 and len(d) > 50_000
        assert "scalar_intensity" in d.fields and d.intensity is not None
        finite = np.isfinite(d.points).all(axis=1)
        assert finite.mean() > 0.99
        assert np.ptp(d.points[finite], axis=0).max() > 5.0  # metres of a real scene


def test_real_kitti_sweeps_and_sequence(data_dir: Path) -> None:
    folder = data_dir / "3d" / "kitti"
    d = read_kitti_bin(need(folder / "000000.bin"))
    assert len(d) == (folder / "000000.bin").stat().st_size // 16
    assert d.points.dtype == np.float32 and d.fields["intensity"].max() <= 1.0
    seq = read_kitti_sequence(
        folder,
        poses=need(folder / "poses_cam_gt_frames000000-000005.txt"),
        calib=need(folder / "calib_Tr_velo_to_cam_seq00.txt"),
    )
    assert len(seq) == 6 and seq.times is None
    velo = seq.velodyne_poses()
    derived = read_kitti_poses(need(folder / "poses_velo_frames000000-000005.DERIVED.txt"))
    np.testing.assert_allclose(velo, derived, atol=1e-6)
    assert len(seq.read(5)) > 100_000


def test_kitti_sequence_folder_layout(tmp_path: Path) -> None:
    vel = tmp_path / "velodyne"
    vel.mkdir()
    for i in range(3):
        np.full((4, 4), i, dtype=np.float32).tofile(vel / f"{i:06d}.bin")
    (tmp_path / "times.txt").write_text("0.0\n0.1\n0.2\n")
    (tmp_path / "poses.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n" * 3)
    (tmp_path / "calib.txt").write_text("P0: " + "0 " * 12 + "\nTr: 1 0 0 0 0 1 0 0 0 0 1 0\n")
    seq = read_kitti_sequence(tmp_path)
    assert len(seq) == 3 and seq.times.tolist() == [0.0, 0.1, 0.2]
    assert seq.read(2).points[0, 0] == 2.0
    np.testing.assert_allclose(seq.velodyne_poses(), np.tile(np.eye(4), (3, 1, 1)))
    (tmp_path / "times.txt").write_text("0.0\n0.1\n")
    with pytest.raises(InputError, match="times.txt.*2 stamps for 3 sweeps"):
        read_kitti_sequence(tmp_path)


GOOD_PLY = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
GOOD_PLY += b"property float z\nend_header\n1 2 3\n4 5 6\n"
GOOD_PCD = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\n"
GOOD_PCD += b"HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n"


@pytest.mark.parametrize(
    ("name", "raw", "what"),
    [
        ("a.ply", GOOD_PLY.replace(b"ply\n", b"plx\n", 1), "not a PLY"),
        ("a.ply", GOOD_PLY.replace(b"end_header", b"end_headr"), "not a PLY"),
        ("a.ply", GOOD_PLY.replace(b"float y", b"flot y"), "bad header line"),
        ("a.ply", GOOD_PLY.replace(b"float z", b"float w"), "lack x, y or z"),
        ("a.ply", GOOD_PLY.replace(b"ascii 1.0", b"binary_little_endian 1.0"), "truncated"),
        ("a.ply", GOOD_PLY[:-4], "truncated"),
        ("a.ply", GOOD_PLY.replace(b"4 5 6", b"4 x 6"), "not a number"),
        ("a.ply", GOOD_PLY.replace(b"vertex 2", b"vertex two"), "bad header line"),
        ("a.pcd", GOOD_PCD[:60], "before its DATA"),
        ("a.pcd", GOOD_PCD.replace(b"DATA ascii\n", b""), "unknown header line"),
        ("a.pcd", GOOD_PCD.replace(b"SIZE 4 4 4", b"SIZE 4 4"), "differ in length"),
        ("a.pcd", GOOD_PCD.replace(b"TYPE F F F", b"TYPE F F Q"), "bad SIZE/TYPE"),
        ("a.pcd", GOOD_PCD.replace(b"DATA ascii", b"DATA binary"), "truncated"),
        ("a.pcd", GOOD_PCD[:-4], "truncated"),
        ("a.pcd", GOOD_PCD.replace(b"POINTS 2", b"POINTS 3"), "WIDTH x HEIGHT"),
        ("a.pcd", GOOD_PCD.replace(b"DATA ascii", b"DATA zip"), "unknown DATA"),
        ("a.pcd", GOOD_PCD.replace(b"VERSION", b"VERSON"), "unknown header line"),
        ("a.bin", b"\x00" * 17, "multiple of 16"),
    ],
)
def test_bad_files_raise_input_error_naming_the_file(tmp_path, name, raw, what) -> None:
    from surveyor.io.point_files import read_points

    path = tmp_path / name
    path.write_bytes(raw)
    with pytest.raises(InputError, match=what) as err:
        read_points(path)
    assert err.value.path == str(path)


def test_good_small_files_read(tmp_path: Path) -> None:
    from surveyor.io.point_files import read_points

    for name, raw in (("a.ply", GOOD_PLY), ("a.pcd", GOOD_PCD)):
        (tmp_path / name).write_bytes(raw)
        assert read_points(tmp_path / name).points.tolist() == [[1, 2, 3], [4, 5, 6]]
    with pytest.raises(InputError, match="unknown point file extension"):
        read_points(tmp_path / "a.xyz")
    with pytest.raises(InputError, match="cannot read"):
        read_points(tmp_path / "missing.ply")


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), st.sampled_from([GOOD_PLY, GOOD_PCD]))
def test_garbled_files_raise_only_input_errors(tmp_path_factory, junk, good) -> None:
    from surveyor.io.point_files import read_points

    cut = len(junk) % (len(good) + 1)
    raw = good[:cut] + junk
    path = tmp_path_factory.mktemp("g") / ("x.ply" if good is GOOD_PLY else "x.pcd")
    path.write_bytes(raw)
    try:
        d = read_points(path)
    except InputError:
        return
    assert d.points.ndim == 2 and d.points.shape[1] == 3


def test_negative_ply_count_is_refused(tmp_path: Path) -> None:
    raw = GOOD_PLY.replace(b"vertex 2", b"vertex -1").replace(b"ascii", b"binary_big_endian")
    (tmp_path / "n.ply").write_bytes(raw)
    with pytest.raises(InputError, match="bad header line"):
        read_ply(tmp_path / "n.ply")
