"""Issue 19, what a new user hit: literal messages, clear one-liners for wrong paths and
non-logs, no empty folders, Ctrl-C, damaged logs, help and start-up, the progress bar,
``info`` on CARMEN and g2o files, topic errors naming the topics there are."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from tests.conftest import need

runner = CliRunner()


def _lines(output: str) -> list[str]:
    return [ln for ln in output.splitlines() if ln.strip()]


def _one_error(r, *words: str) -> str:  # type: ignore[no-untyped-def]
    """The run failed with exit code 2 and one line holding ``words``; returns the line."""
    assert "Traceback" not in r.output
    assert r.exit_code == 2, r.output
    lines = _lines(r.output)
    assert len(lines) == 1, r.output
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# 1. literal printing


def test_bad_config_yaml_prints_the_parser_text_literally(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("input:\n  scan_topic: [a\n")
    r = runner.invoke(
        app, ["map", str(tmp_path / "x.bag"), "-o", str(tmp_path / "o"), "--config", str(bad)]
    )
    assert r.exit_code == 2
    assert "expected ',' or ']'" in r.output and "scan_topic: [a" in r.output


def test_paths_with_brackets_are_printed_literally(tmp_path: Path) -> None:
    missing = tmp_path / "[red]run[/red].bag"
    r = runner.invoke(app, ["map", str(missing), "-o", str(tmp_path / "o")])
    _one_error(r, "[red]run[/red].bag")


# 2. an output path that is a file


@pytest.mark.parametrize("cmd", [["sim", "office"], ["map", "LOG"], ["odometry", "LOG"]])
def test_output_path_that_is_a_file_is_one_clear_line(tmp_path: Path, cmd: list[str]) -> None:
    log = tmp_path / "log.bag"
    log.write_bytes(b"#ROSBAG V2.0\n")
    out = tmp_path / "taken"
    out.write_text("mine")
    args = [str(log) if a == "LOG" else a for a in cmd]
    r = runner.invoke(
        app, [*args, "-o", str(out), "--quiet"] if cmd[0] != "sim" else [*args, "-o", str(out)]
    )
    line = _one_error(r, "taken", "is a file, not a folder")
    assert "Errno" not in line
    assert out.read_text() == "mine"


# 3. things that are not logs


def test_a_directory_is_said_to_be_a_directory(tmp_path: Path) -> None:
    d = tmp_path / "logs"
    d.mkdir()
    line = _one_error(runner.invoke(app, ["info", str(d)]), "is a directory")
    assert "metadata file" not in line.split("(")[0]


def test_an_empty_file_is_said_to_be_empty(tmp_path: Path) -> None:
    empty = tmp_path / "run.bag"
    empty.touch()
    _one_error(runner.invoke(app, ["info", str(empty)]), "run.bag", "empty file")


def test_a_text_file_named_bag_is_not_a_log(tmp_path: Path) -> None:
    text = tmp_path / "notes.bag"
    text.write_text("meeting notes\n")
    _one_error(
        runner.invoke(app, ["info", str(text)]), "not a ROS 1 bag, ROS 2 bag, MCAP or CARMEN log"
    )


# 4. failed runs


def test_a_failed_run_leaves_no_folder_and_no_blank_line(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"\x00garbage" * 100)
    out = tmp_path / "out"
    r = runner.invoke(app, ["map", str(junk), "-o", str(out)])
    assert r.exit_code == 2
    assert not out.exists()
    assert r.output.startswith("error: ")


# 5. Ctrl-C


def test_ctrl_c_during_map_says_so_and_exits_130(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import surveyor.pipelines.map_job as map_job

    def interrupted(*args: object, **kw: object) -> None:
        (tmp_path / "out").mkdir()
        (tmp_path / "out" / "config.yaml").write_text("{}")
        raise KeyboardInterrupt

    monkeypatch.setattr(map_job, "map_log", interrupted)
    log = tmp_path / "log.bag"
    log.write_bytes(b"#ROSBAG V2.0\n")
    r = runner.invoke(app, ["map", str(log), "-o", str(tmp_path / "out"), "--quiet"])
    assert r.exit_code == 130
    lines = _lines(r.output)
    assert len(lines) == 1 and lines[0].startswith("interrupted after")
    assert "config.yaml" in lines[0] and "not finished" in lines[0]


# 6. a truncated bag


def test_a_truncated_bag_says_what_was_lost(tmp_path: Path, data_dir: Path) -> None:
    bag = need(data_dir / "laser" / "hokuyo_scans.bag")
    cut = tmp_path / "cut.bag"
    cut.write_bytes(bag.read_bytes()[:600_000])
    r = runner.invoke(
        app, ["map", str(cut), "-o", str(tmp_path / "o"), "--quiet", "--profile", "none"]
    )
    assert r.exit_code == 0, r.output
    damaged = [ln for ln in _lines(r.output) if "damaged log" in ln]
    assert len(damaged) == 1
    assert "1 message skipped" in damaged[0]  # once, not once per pass over the log
    assert "file ends inside a record" in damaged[0]
    assert "scans read on /scan cover 20.8 s" in damaged[0]
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    assert sum(report["messages_skipped"].values()) == 1 and report["read_loss"]


# 7. help, version, start-up


def _help_texts() -> dict[str, str]:
    out = {}
    for cmd in ([], ["map"], ["localize"], ["odometry"], ["preprocess"], ["sim"], ["info"],
                ["trajectory"], ["plot-map"], ["eval", "ate"], ["eval", "rpe"],
                ["eval", "relations"], ["config", "show"]):  # fmt: skip
        r = runner.invoke(app, [*cmd, "--help"])
        assert r.exit_code == 0, r.output
        out[" ".join(cmd)] = r.output
    return out


def test_help_names_value_types_and_single_flags() -> None:
    for cmd, text in _help_texts().items():
        assert "<list[str]>" not in text, cmd  # (arguments keep typer's type label)
        assert "--no-no-" not in text and "--no-quiet" not in text, cmd
        if "--set" in text:
            after = text.split("--set", 1)[1]
            assert "repeat" in re.split(r"\n\W+--", after, maxsplit=1)[0], cmd


def test_help_in_a_pipe_is_not_wrapped_at_80_columns() -> None:
    text = _help_texts()["map"]
    assert (
        "Profile: auto (chosen from the log), none, or a name (surveyor config profiles)." in text
    )


def test_version() -> None:
    from surveyor import __version__

    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.strip() == f"surveyor {__version__}"


def test_cli_start_up_imports_no_heavy_modules() -> None:
    code = (
        "import sys; import surveyor.cli.main; "
        "print(' '.join(m for m in ('numpy', 'scipy', 'numba', 'matplotlib', 'rosbags', "
        "'surveyor.pipelines.map_job', 'surveyor.mapping') if m in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == ""


def test_sim_help_names_the_built_in_worlds() -> None:
    from surveyor.cli.sim_cmd import WORLD_NAMES
    from surveyor.sim.worlds import list_worlds

    assert list(WORLD_NAMES) == list_worlds()


# 8. the progress bar


def test_progress_shows_no_none_total_and_names_phases() -> None:
    from surveyor.cli.common import job_progress, rtf_progress, start_phase

    bar = job_progress("mapping", "scans", quiet=True)
    task = bar.add_task("reading the log", total=None, rtf="")
    count = bar.columns[3]
    assert str(count.render(bar.tasks[0])) == ""  # not "0/None scans"
    rtf_progress(bar, task, description="matching scans")(5, 10, 1.0)
    assert str(count.render(bar.tasks[0])) == "5/10 scans"
    rtf_progress(bar, task)(6, -1, 1.0)  # a total the index does not know
    assert str(count.render(bar.tasks[0])) == "6 scans"
    start_phase(bar, task, "final optimization")
    t = bar.tasks[0]
    assert t.description == "final optimization" and t.total is None  # pulses, not 100 %
    assert str(count.render(t)) == ""


# 9. info on a CARMEN corrected log


def test_info_on_carmen_suggests_no_clock_sync_that_would_change_nothing(data_dir: Path) -> None:
    log = need(data_dir / "carmen" / "intel-corrected.log.gz")
    r = runner.invoke(app, ["info", str(log), "--json"])
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    assert not any("--sync" in s for s in data["suggestions"])


def test_info_on_carmen_still_flags_a_sensor_on_another_clock(tmp_path: Path) -> None:
    log = tmp_path / "two_clocks.log"
    rows = [f"ODOM {i * 0.1} 0 0 0 0 0 {100 + i} host {100 + i}" for i in range(20)]
    beams = " ".join(["1.0"] * 3)
    rows += [f"FLASER 3 {beams} 0 0 0 0 0 0 {900 + i} host {900 + i}" for i in range(20)]
    log.write_text("\n".join(sorted(rows, key=lambda r: float(r.split()[-1]))) + "\n")
    data = json.loads(runner.invoke(app, ["info", str(log), "--json"]).stdout)
    assert any("--sync auto" in s for s in data["suggestions"])


# 10. info on a g2o file


def test_info_summarises_a_g2o_file(tmp_path: Path) -> None:
    g = tmp_path / "square.g2o"
    info = "1 0 0 1 0 1"
    g.write_text(
        "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 2 1 1 0\nFIX 0\n"
        f"EDGE_SE2 0 1 1 0 0 {info}\nEDGE_SE2 1 2 0 1 0 {info}\nEDGE_SE2 2 0 -1 -1 0 {info}\n"
    )
    r = runner.invoke(app, ["info", str(g)])
    assert r.exit_code == 0, r.output
    assert "g2o 2D" in r.output and "3 vertices" in r.output
    assert "3 edges: 2 sequential (i → i+1), 1 others (loop closures)" in r.output
    data = json.loads(runner.invoke(app, ["info", str(g), "--json"]).stdout)
    assert data["vertices"] == 3 and data["fixed_vertices"] == [0]


# 11. topic errors


def test_topic_errors_list_the_topics_there_are(tmp_path: Path, data_dir: Path) -> None:
    scans = need(data_dir / "laser" / "hokuyo_scans.bag")
    r = runner.invoke(
        app,
        [
            "map",
            str(scans),
            "-o",
            str(tmp_path / "o"),
            "--set",
            "input.scan_topic=/nope",
            "--quiet",
        ],
    )
    _one_error(r, "'/nope' is not in the log", "topics in the log: /scan [LaserScan]")
    no_scan = need(data_dir / "fusion" / "jackal_imu_odom.bag")
    r = runner.invoke(app, ["map", str(no_scan), "-o", str(tmp_path / "o"), "--quiet"])
    _one_error(r, "no LaserScan topic", "/imu/data [Imu]")
    r = runner.invoke(app, ["trajectory", str(scans), "-o", str(tmp_path / "t.tum")])
    _one_error(r, "no Odometry or PoseStamped topic", "/scan [LaserScan]")
