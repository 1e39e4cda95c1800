"""Bad input through the real CLI: one line naming the file, never a traceback."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from surveyor.cli.main import app

runner = CliRunner()


def _no_traceback(r) -> None:  # type: ignore[no-untyped-def]
    assert "Traceback" not in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)


def test_info_on_carmen_with_garbage_lines_counts_skips(tmp_path: Path) -> None:
    log = tmp_path / "bad.log"
    log.write_text(
        "ODOM 0 0 0 0 0 0 1.0 host 1.0\n"
        "FLASER 3 1.0 1.0\n"
        "ODOM x y z 0 0 0 2.0 host 2.0\n"
        "ODOM 1 0 0 0 0 0 3.0 host 3.0\n"
    )
    r = runner.invoke(app, ["info", str(log), "--json"])
    _no_traceback(r)
    assert r.exit_code == 0
    assert '"skipped"' in r.stdout or "skip" in r.stdout


def test_eval_on_unreadable_trajectory_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.tum"
    bad.write_text("not a trajectory\n")
    r = runner.invoke(app, ["eval", "ate", str(bad), str(bad)])
    _no_traceback(r)
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and str(bad) in lines[0]


def test_map_on_missing_and_garbage_files(tmp_path: Path) -> None:
    r = runner.invoke(app, ["map", str(tmp_path / "nope.bag"), "-o", str(tmp_path / "o")])
    _no_traceback(r)
    assert r.exit_code == 2 and "nope.bag" in r.output
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"\x00garbage" * 100)
    r = runner.invoke(app, ["map", str(junk), "-o", str(tmp_path / "o2"), "--quiet"])
    _no_traceback(r)
    assert r.exit_code == 2 and "junk.bag" in r.output
