"""`surveyor navigate` and `surveyor barn` through the CLI: goals reached in the simulated
office (differential drive, and a car through the speed controller at 50 Hz within its
limits), a BARN world from its SDF file, and bad requests (one line, a report saying why)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.pipelines.navigation_stack import robot_spec

runner = CliRunner()
BARN = Path(__file__).resolve().parents[2] / "shared" / "data" / "navigation" / "barn"


def _run(args: list[str]):
    return runner.invoke(app, args)


def test_diff_drive_reaches_a_goal_in_the_office(tmp_path: Path) -> None:
    out = tmp_path / "nav"
    r = _run(["navigate", "office", "--goal", "10,4.5", "-o", str(out)])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "succeeded" and rep["goals_reached"] == 1
    assert rep["min_clearance_m"] > 0.05 and rep["path_length_m"] > 8.0
    assert (out / "path.png").stat().st_size > 0
    with (out / "run.mcap").open("rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert {"/scan", "/tf", "/costmap", "/plan", "/cmd_vel"} <= topics


def test_car_follows_intermediate_goals_within_its_limits(tmp_path: Path) -> None:
    out = tmp_path / "car"
    args = ["navigate", "office", "--robot", "ackermann", "--start", "10,10.1,0"]
    args += ["--via", "22.5,10.1,0", "--goal", "24.7,5.2,-1.5708", "-o", str(out)]
    r = _run(args)
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["goals_reached"] == 2
    assert rep["command_rate_hz"] == pytest.approx(50.0, rel=1e-6)
    lim = robot_spec("ackermann").car_limits()
    ext = rep["command_extremes"]
    assert ext["steering"] <= lim.max_steering + 1e-9
    assert ext["steering_rate"] <= lim.max_steering_rate * (1 + 1e-6)
    assert ext["acceleration"] <= lim.max_accel * (1 + 1e-6)
    assert ext["speed"] <= lim.max_speed + 1e-9


def _on_a_wall() -> str:
    from surveyor.sim.worlds import get_world

    x1, y1, x2, y2 = get_world("office").segments[0]
    return f"{(x1 + x2) / 2},{(y1 + y2) / 2}"


@pytest.mark.parametrize(
    ("goal", "words"),
    [(_on_a_wall(), "collision"), ("-20,-20", "off the map")],
)
def test_a_goal_that_cannot_be_planned_fails_with_the_reason(
    tmp_path: Path, goal: str, words: str
) -> None:
    out = tmp_path / "bad"
    r = _run(["navigate", "office", "--goal", goal, "-o", str(out)])
    assert r.exit_code == 1
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "failed" and words in rep["reason"], rep["reason"]
    assert "Traceback" not in r.output


def test_a_malformed_sdf_is_one_line_and_a_report(tmp_path: Path) -> None:
    bad = tmp_path / "bad.world"
    bad.write_text("<sdf><world><model name='a'><pose>1 2</pose></model></world>")
    out = tmp_path / "out"
    r = _run(["navigate", str(bad), "--goal", "1,1", "--start", "0,0,0", "-o", str(out)])
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), r.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "error" and "bad.world" in rep["reason"]


def test_barn_world_from_its_sdf_file(tmp_path: Path) -> None:
    world = BARN / "worlds" / "world_0.world"
    if not world.exists():
        pytest.skip(f"BARN data file {world} is absent")
    out = tmp_path / "barn"
    r = _run(["barn", str(world), "-o", str(out)])
    assert r.exit_code == 0, r.output
    res = json.loads((out / "barn.json").read_text())
    row = res["worlds"][0]
    assert row["status"] == "succeeded" and 0.125 <= row["score"] <= 0.5
    assert res["success_rate"] == 1.0 and set(res) >= {"mean_score", "collision_rate"}
    assert (out / "world_0" / "report.json").exists()


def test_a_map_yaml_is_a_world(tmp_path: Path) -> None:
    """The office's walls as a map.yaml: its occupied cells become the simulator's walls and
    the robot's static map."""
    from surveyor.io.map_files import write_map
    from surveyor.pipelines.navigation_world import load_world

    occ = load_world("office").occupancy
    assert occ is not None
    write_map(occ, tmp_path / "office.yaml")
    out = tmp_path / "nav"
    r = _run(
        ["navigate", str(tmp_path / "office.yaml"), "--start", "4,10,-1.5708"]
        + ["--goal", "10,4.5", "-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "succeeded" and rep["map_given"] is True
