"""SDF worlds as 2D obstacles: the BARN worlds, nested poses, boxes, includes, bad files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from surveyor.core.errors import InputError
from surveyor.io.barn_files import read_barn_path
from surveyor.io.sdf_world import parse_sdf_world, read_sdf_world
from tests.conftest import DATA, need

BARN = DATA / "navigation" / "barn"


def _world(body: str, name: str = "w") -> str:
    return f"<sdf version='1.6'><world name='{name}'>{body}</world></sdf>"


def _cylinder(name: str, pose: str, radius: float = 0.1, link_pose: str = "") -> str:
    lp = f"<pose>{link_pose}</pose>" if link_pose else ""
    return (
        f"<model name='{name}'><static>1</static><pose>{pose}</pose><link name='l'>{lp}"
        f"<collision name='c'><geometry><cylinder><radius>{radius}</radius><length>1</length>"
        "</cylinder></geometry></collision></link></model>"
    )


# --- the real BARN worlds ---------------------------------------------------------------------


def test_barn_world_0_cylinders_once_each_inside_the_field():
    w = read_sdf_world(need(BARN / "worlds" / "world_0.world"))
    c = w.circles
    assert 200 <= len(c) <= 300
    # the <state> block repeats every pose: each cylinder must appear once
    assert len(np.unique(np.round(c[:, :2], 6), axis=0)) == len(c)
    assert len(c) == 209  # unit_cylinder_0 .. unit_cylinder_208
    np.testing.assert_allclose(c[:, 2], 0.075)
    assert c[:, 0].min() >= -4.5 and c[:, 0].max() <= 0.0
    assert c[:, 1].min() >= 0.0 and c[:, 1].max() <= 9.6
    # centres on the 0.15 m lattice, offset by one radius
    k = (c[:, :2] - 0.075) / 0.15
    np.testing.assert_allclose(k, np.round(k), atol=1e-6)
    assert w.skipped == {"plane": 1}  # the ground plane
    assert w.circle_static.all() and len(w.boxes) == 0


def test_barn_reference_path_clears_the_cylinders():
    w = read_sdf_world(need(BARN / "worlds" / "world_0.world"))
    path = read_barn_path(need(BARN / "path_files" / "path_0.npy"))
    cells = np.load(BARN / "path_files" / "path_0.npy")
    assert path.shape == cells.shape
    np.testing.assert_allclose(path[0], [cells[0, 0] * 0.15 - 4.575, cells[0, 1] * 0.15 + 5.075])
    gap = np.hypot(*(path[:, None, :] - w.circles[None, :, :2]).transpose(2, 0, 1)).min()
    assert gap > 0.3  # a collision-free path keeps well away from every cylinder centre


def test_read_barn_path_rejects_bad_files(tmp_path: Path):
    bad = tmp_path / "p.npy"
    np.save(bad, np.zeros((4, 3)))
    with pytest.raises(InputError, match=r"shape \(4, 3\)"):
        read_barn_path(bad)
    (tmp_path / "t.npy").write_text("not numpy")
    with pytest.raises(InputError) as e:
        read_barn_path(tmp_path / "t.npy")
    assert "\n" not in str(e.value)


# --- hand-written SDF -------------------------------------------------------------------------


def test_model_link_and_collision_poses_compose():
    body = (
        "<model name='m'><pose>1 2 0 0 0 1.5707963267948966</pose>"
        "<link name='l'><pose>1 0 0 0 0 0</pose>"
        "<collision name='c'><pose>0 0.5 0 0 0 0</pose><geometry><cylinder><radius>0.2</radius>"
        "<length>1</length></cylinder></geometry></collision></link></model>"
    )
    w = parse_sdf_world(_world(body))
    # yaw 90°: the link's +x is the world's +y, the collision's +y the world's -x
    np.testing.assert_allclose(w.circles, [[0.5, 3.0, 0.2]], atol=1e-12)
    assert w.name == "w" and w.models == 1 and not w.circle_static[0]


def test_nested_models_and_static_inherit():
    inner = _cylinder("inner", "0 1 0 0 0 0").replace("<static>1</static>", "")
    pose = "<pose>10 0 0 0 0 3.141592653589793</pose>"
    body = f"<model name='outer'><static>true</static>{pose}{inner}</model>"
    w = parse_sdf_world(_world(body))
    np.testing.assert_allclose(w.circles, [[10.0, -1.0, 0.1]], atol=1e-12)
    assert w.circle_static.tolist() == [True] and w.models == 2


def test_boxes_are_oriented_rectangles():
    body = (
        "<model name='b'><pose>1 1 0.5 0 0 0.3</pose><link name='l'><collision name='c'>"
        "<pose>0 0 0 0 0 0.2</pose><geometry><box><size>2 1 1</size></box></geometry>"
        "</collision></link></model>"
    )
    w = parse_sdf_world(_world(body))
    np.testing.assert_allclose(w.boxes, [[1.0, 1.0, 0.5, 2.0, 1.0]], atol=1e-12)
    assert len(w.circles) == 0


def test_upside_down_box_keeps_its_footprint_and_tilted_cylinders_are_skipped():
    flipped = (
        "<model name='b'><link name='l'><collision name='c'><pose>0 0 0 3.141592653589793 0 0"
        "</pose><geometry><box><size>2 1 1</size></box></geometry></collision></link></model>"
    )
    tilted = _cylinder("t", "0 0 0 0.5 0 0")
    w = parse_sdf_world(_world(flipped + tilted))
    np.testing.assert_allclose(w.boxes[0, [0, 1, 3, 4]], [0, 0, 2, 1])
    assert len(w.circles) == 0 and w.skipped == {"tilted": 1}


def test_state_block_is_not_counted_again():
    state = (
        "<state world_name='w'><model name='a'><pose>5 5 0 0 0 0</pose>"
        "<link name='l'><pose>5 5 0 0 0 0</pose></link></model></state>"
    )
    w = parse_sdf_world(_world(_cylinder("a", "5 5 0 0 0 0") + state))
    np.testing.assert_allclose(w.circles, [[5, 5, 0.1]])


def test_planes_meshes_spheres_and_remote_includes_are_counted():
    def shape(name: str, geometry: str) -> str:
        return (
            f"<model name='{name}'><link name='l'><collision name='c'><geometry>{geometry}"
            "</geometry></collision></link></model>"
        )

    body = (
        shape("g", "<plane><normal>0 0 1</normal></plane>")
        + shape("m", "<mesh><uri>model://x/a.dae</uri></mesh>")
        + shape("s", "<sphere><radius>1</radius></sphere>")
        + "<include><uri>model://not_here</uri></include>"
        + "<include><uri>https://fuel.example/models/x</uri></include>"
    )
    w = parse_sdf_world(_world(body))
    assert w.skipped == {"include": 2, "mesh": 1, "plane": 1, "sphere": 1}
    assert len(w.circles) == 0 and len(w.boxes) == 0


def test_local_include_with_pose_override(tmp_path: Path):
    model = tmp_path / "models" / "post"
    model.mkdir(parents=True)
    (model / "model.config").write_text("<model><name>post</name><sdf>post.sdf</sdf></model>")
    (model / "post.sdf").write_text(
        f"<sdf version='1.6'>{_cylinder('post', '9 9 0 0 0 0', 0.3)}</sdf>"
    )
    world = tmp_path / "w.world"
    body = (
        "<include><uri>model://post</uri><pose>1 2 0 0 0 0</pose></include>"
        "<include><uri>model://post</uri></include>"
    )
    world.write_text(_world(body))
    w = read_sdf_world(world)
    np.testing.assert_allclose(w.circles, [[1, 2, 0.3], [9, 9, 0.3]])
    assert w.skipped == {}


def test_degrees_and_quaternion_poses():
    deg = _cylinder("d", "0 0 0 0 0 90", link_pose="1 0 0 0 0 0").replace(
        "<pose>0 0 0 0 0 90</pose>", "<pose degrees='true'>0 0 0 0 0 90</pose>"
    )
    q = math.sqrt(0.5)
    quat = (
        f"<model name='q'><pose rotation_format='quat_xyzw'>0 0 0 0 0 {q} {q}</pose>"
        "<link name='l'><pose>2 0 0 0 0 0</pose><collision name='c'><geometry><box>"
        "<size>1 1 1</size></box></geometry></collision></link></model>"
    )
    w = parse_sdf_world(_world(deg + quat))
    np.testing.assert_allclose(w.circles[0, :2], [0, 1], atol=1e-12)
    np.testing.assert_allclose(w.boxes[0, :3], [0, 2, math.pi / 2], atol=1e-12)


# --- malformed input: one-line InputErrors ----------------------------------------------------


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<sdf><world name='w'><model name='a'></world></sdf>", r"not well-formed XML at line 1"),
        ("", r"not well-formed XML"),
        ("<sdf><model name='a'/></sdf>", r"no <world> element"),
        (_world(_cylinder("a", "1 2 0 0 0")), r"model 'a' <pose> has 5 values, needs 6"),
        (_world(_cylinder("a", "1 two 0 0 0 0")), r"model 'a' <pose>: .* is not numbers"),
        (_world(_cylinder("a", "1 nan 0 0 0 0")), r"is not finite"),
        (_world(_cylinder("a", "0 0 0 0 0 0", radius=-1)), r"<radius> must be positive"),
        (_world(_cylinder("a", "0 0 0 0 0 0", radius="x")), r"<radius>: 'x' is not numbers"),  # type: ignore[arg-type]
        (_world(_cylinder("a", "0 0 0 0 0 0").replace("<static>1", "<static>yes")), r"<static>"),
        (
            _world("<model name='a'><link name='l'><collision name='c'/></link></model>"),
            r"collision 'c' has no <geometry>",
        ),
        (
            _world(
                "<model name='a'><link name='l'><collision name='c'><geometry><box><size>1 1"
                "</size></box></geometry></collision></link></model>"
            ),
            r"<box> <size> has 2 values, needs 3",
        ),
    ],
)
def test_malformed_worlds_are_one_line_input_errors(text: str, match: str):
    with pytest.raises(InputError, match=match) as e:
        parse_sdf_world(text, "bad.world")
    assert "\n" not in str(e.value)
    assert e.value.path == "bad.world"


def test_unreadable_file_and_include_cycle(tmp_path: Path):
    with pytest.raises(InputError, match="cannot read"):
        read_sdf_world(tmp_path / "missing.world")
    loop = tmp_path / "loop.sdf"
    loop.write_text("<sdf><model name='m'><include><uri>loop.sdf</uri></include></model></sdf>")
    world = tmp_path / "w.world"
    world.write_text(_world("<include><uri>loop.sdf</uri></include>"))
    with pytest.raises(InputError, match="includes itself"):
        read_sdf_world(world)


def test_broken_included_file_names_that_file(tmp_path: Path):
    (tmp_path / "bad.sdf").write_text("<sdf><model name='m'>")
    world = tmp_path / "w.world"
    world.write_text(_world("<include><uri>file://bad.sdf</uri></include>"))
    with pytest.raises(InputError) as e:
        read_sdf_world(world)
    assert e.value.path.endswith("bad.sdf") and "not well-formed" in e.value.what
