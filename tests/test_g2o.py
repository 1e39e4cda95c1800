"""g2o reading/writing: real benchmark files, bad rows, edges-only guesses, round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from surveyor.core import se2
from surveyor.core.errors import InputError
from surveyor.core.pose_graph_data import PoseGraph3D, PoseGraphFile
from surveyor.io.g2o import read_g2o, read_g2o_2d, read_g2o_3d, write_g2o
from surveyor.io.read_report import ReadReport
from tests.conftest import need

# Counted independently with: grep -c '^VERTEX' f; grep -c '^EDGE' f; and for edges-only files
# awk '$1=="EDGE_SE2"{print $2; print $3}' f | sort -u | wc -l for the vertex count.
POSEGRAPHS = {
    # file: (dimension, vertices, edges, edges only)
    "CSAIL.g2o": (2, 1045, 1172, True),
    "M3500.g2o": (2, 3500, 5453, False),
    "MIT.g2o": (2, 808, 827, False),
    "ais2klinik.g2o": (2, 15115, 16727, False),
    "city10000.g2o": (2, 10000, 20687, False),
    "intel.g2o": (2, 1728, 2512, False),
    "kitti_00.g2o": (2, 4541, 4677, True),
    "manhattan.g2o": (2, 3500, 5453, True),
    "parking-garage.g2o": (3, 1661, 6275, False),
    "smallGrid3D.g2o": (3, 125, 297, False),
    "sphere2500.g2o": (3, 2500, 4949, False),
    "tinyGrid3D.g2o": (3, 9, 11, False),
}


@pytest.mark.parametrize("name", sorted(POSEGRAPHS))
def test_real_posegraph_counts(data_dir: Path, name: str) -> None:
    dim, nv, ne, edges_only = POSEGRAPHS[name]
    report = ReadReport(name)
    g = read_g2o(need(data_dir / "posegraph" / name), report)
    assert isinstance(g, PoseGraphFile if dim == 2 else PoseGraph3D)
    assert (g.num_vertices, g.num_edges, g.guess_from_edges) == (nv, ne, edges_only)
    assert report.total_skipped == 0
    assert np.allclose(g.information, np.swapaxes(g.information, 1, 2))
    rows = g.index_of(g.edge_j)  # every edge names a known vertex
    assert len(rows) == ne


def test_intel_first_edge_values(data_dir: Path) -> None:
    g = read_g2o_2d(need(data_dir / "posegraph" / "intel.g2o"))
    # the file's first EDGE_SE2 line, read by eye
    line = next(
        ln for ln in (data_dir / "posegraph" / "intel.g2o").read_text().splitlines()
        if ln.startswith("EDGE_SE2")
    )  # fmt: skip
    v = [float(t) for t in line.split()[3:]]
    np.testing.assert_array_equal(g.measurements[0], v[:3])
    i11, i12, i13, i22, i23, i33 = v[3:]
    want = np.array([[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]])
    np.testing.assert_array_equal(g.information[0], want)


def test_edges_only_chain_matches_vertex_file(data_dir: Path) -> None:
    """manhattan.g2o is M3500 without vertices; M3500's vertices are its odometry chain."""
    chained = read_g2o_2d(need(data_dir / "posegraph" / "manhattan.g2o"))
    given_ = read_g2o_2d(need(data_dir / "posegraph" / "M3500.g2o"))
    assert chained.guess_from_edges and not given_.guess_from_edges
    np.testing.assert_array_equal(chained.ids, given_.ids)
    d = se2.between(chained.poses, given_.poses)
    assert np.abs(d[:, :2]).max() < 5e-3  # 3500 chained steps vs. the file's 6-digit values
    assert np.abs(d[:, 2]).max() < 1e-4


def test_edges_only_reverse_edges_and_components(tmp_path: Path) -> None:
    info = "1 0 0 1 0 1"
    p = tmp_path / "e.g2o"
    p.write_text(
        f"EDGE_SE2 0 1 1 0 0.5 {info}\n"
        f"EDGE_SE2 2 1 1 0 0 {info}\n"  # reverse odometry edge: inverted
        f"EDGE_SE2 3 4 0 2 0 {info}\n"  # another component: starts at the origin
    )
    g = read_g2o_2d(p)
    assert g.guess_from_edges
    np.testing.assert_allclose(g.poses[1], [1, 0, 0.5])
    np.testing.assert_allclose(g.poses[2], se2.compose([1, 0, 0.5], se2.inverse([1, 0, 0])))
    np.testing.assert_allclose(g.poses[3], [0, 0, 0])
    np.testing.assert_allclose(g.poses[4], [0, 2, 0])


BAD_2D = """\
# a comment
VERTEX_SE2 0 0 0 0
VERTEX_SE2 1 1 0 0
VERTEX_SE2 2 1 x 0
VERTEX_SE2 1 5 5 5
VERTEX_SE2 3 1 0
EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1
EDGE_SE2 0 1 1 0 nan 1 0 0 1 0 1
EDGE_SE2 1 7 1 0 0 1 0 0 1 0 1
VERTEX_XY 9 1 2
VERTEX_SE3:QUAT 5 0 0 0 0 0 0 1
EDGE_SE2 0.5 1 1 0 0 1 0 0 1 0 1
FIX 0 42
"""


def test_bad_rows_skipped_and_counted(tmp_path: Path) -> None:
    p = tmp_path / "bad.g2o"
    p.write_text(BAD_2D)
    report = ReadReport(str(p))
    g = read_g2o_2d(p, report)
    assert list(g.ids) == [0, 1]
    assert g.num_edges == 1
    assert list(g.fixed) == [0]
    assert report.total_skipped == 9
    lines = sorted(int(m.split("record line ")[1].split(":")[0]) for m in report.problems)
    assert lines == [4, 5, 6, 8, 9, 10, 11, 12, 13]
    assert all(m.startswith(str(p)) for m in report.problems)
    assert report.read["EDGE_SE2"] == 1  # the dangling edge is not counted as read

    with pytest.raises(InputError) as e:
        read_g2o(p, strict=True)
    assert e.value.record == "line 4" and e.value.path == str(p)


def test_wrong_dimension_and_empty(tmp_path: Path) -> None:
    p = tmp_path / "a.g2o"
    p.write_text("VERTEX_SE2 0 0 0 0\n")
    with pytest.raises(InputError):
        read_g2o_3d(p)
    p.write_text("# nothing\n\n")
    with pytest.raises(InputError):
        read_g2o(p)
    p.write_text("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 0\n")  # zero quaternion
    with pytest.raises(InputError):
        read_g2o(p, strict=True)


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False)


@st.composite
def graphs_2d(draw: st.DrawFn) -> PoseGraphFile:
    n = draw(st.integers(2, 8))
    m = draw(st.integers(1, 10))
    ids = np.asarray(draw(st.lists(st.integers(0, 10**6), min_size=n, max_size=n, unique=True)))
    ei = np.asarray(draw(st.lists(st.sampled_from(list(ids)), min_size=m, max_size=m)))
    ej = np.asarray(draw(st.lists(st.sampled_from(list(ids)), min_size=m, max_size=m)))
    ut = draw(arrays(np.float64, (m, 6), elements=finite))
    info = np.zeros((m, 3, 3))
    iu = np.triu_indices(3)
    info[:, iu[0], iu[1]] = ut
    info[:, iu[1], iu[0]] = ut
    return PoseGraphFile(
        ids=ids.astype(np.int64),
        poses=draw(arrays(np.float64, (n, 3), elements=finite)),
        edge_i=ei.astype(np.int64),
        edge_j=ej.astype(np.int64),
        measurements=draw(arrays(np.float64, (m, 3), elements=finite)),
        information=info,
        fixed=np.unique(ids[: draw(st.integers(0, n))]).astype(np.int64),
    )


@settings(max_examples=40, deadline=None)
@given(g=graphs_2d())
def test_roundtrip_2d(tmp_path_factory: pytest.TempPathFactory, g: PoseGraphFile) -> None:
    p = tmp_path_factory.mktemp("g2o") / "g.g2o"
    write_g2o(p, g)
    r = read_g2o_2d(p)
    for f in ("ids", "poses", "edge_i", "edge_j", "measurements", "information", "fixed"):
        np.testing.assert_array_equal(getattr(r, f), getattr(g, f), err_msg=f)


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 6),
    seed=st.integers(0, 2**32 - 1),
    edges_only=st.booleans(),
)
def test_roundtrip_3d(
    tmp_path_factory: pytest.TempPathFactory, n: int, seed: int, edges_only: bool
) -> None:
    rng = np.random.default_rng(seed)

    def unit(k: int) -> np.ndarray:
        q = rng.normal(size=(k, 4))
        return q / np.linalg.norm(q, axis=1, keepdims=True)

    m = n + 1
    a = rng.normal(size=(m, 6, 6))
    g = PoseGraph3D(
        ids=np.arange(n + 1, dtype=np.int64) * 3,
        positions=rng.normal(size=(n + 1, 3)) * 100,
        quats=unit(n + 1),
        edge_i=np.r_[np.arange(n), 0].astype(np.int64) * 3,
        edge_j=np.r_[np.arange(1, n + 1), n].astype(np.int64) * 3,
        meas_positions=rng.normal(size=(m, 3)),
        meas_quats=unit(m),
        information=a @ np.swapaxes(a, 1, 2),
    )
    p = tmp_path_factory.mktemp("g2o") / "g.g2o"
    write_g2o(p, g, vertices=not edges_only)
    r = read_g2o_3d(p)
    assert r.guess_from_edges == edges_only
    np.testing.assert_array_equal(r.edge_i, g.edge_i)
    np.testing.assert_array_equal(r.meas_positions, g.meas_positions)
    np.testing.assert_allclose(r.meas_quats, g.meas_quats, rtol=0, atol=1e-15)
    iu = np.triu_indices(6)
    np.testing.assert_array_equal(r.information[:, iu[0], iu[1]], g.information[:, iu[0], iu[1]])
    if not edges_only:
        np.testing.assert_array_equal(r.positions, g.positions)
        np.testing.assert_allclose(r.quats, g.quats, rtol=0, atol=1e-15)
    else:  # the chain of edges 0->1->...->n from the origin reproduces the composed poses
        from surveyor.core import se3

        mats = se3.from_translation_quat(g.meas_positions, g.meas_quats)
        want = np.eye(4)
        for k in range(n):
            want = want @ mats[k]
        got = se3.from_translation_quat(r.positions[-1], r.quats[-1])
        np.testing.assert_allclose(got, want, atol=1e-9)
