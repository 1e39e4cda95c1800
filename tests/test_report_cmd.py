"""``surveyor report DIR``: one self-contained report.html of a job folder."""

from __future__ import annotations

import base64
import json
import re
from io import BytesIO
from pathlib import Path

import pytest
from PIL import Image
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.errors import InputError
from surveyor.pipelines.run_report import write_run_report
from surveyor.viz.report_html import report_sections


def _png(colour: tuple[int, int, int]) -> bytes:
    buf = BytesIO()
    Image.new("RGB", (8, 6), colour).save(buf, format="PNG")
    return buf.getvalue()


def _job(d: Path, pngs: dict[str, bytes], report: dict[str, object] | None, config: bool) -> Path:
    d.mkdir()
    for name, data in pngs.items():
        (d / name).write_bytes(data)
    if report is not None:
        (d / "report.json").write_text(json.dumps(report))
    if config:
        (d / "config.yaml").write_text("output:\n  resolution: 0.05  # m\n")
    return d


MAPPING = {
    "method": "graph",
    "scans_used": 151,
    "wall_seconds": 3.71234,
    "profile": "none",
    "profile_reasons": ["0% of the scan stamps come in bursts"],
    "profile_keys": [],
    "warnings": ["sim.mcap: sensor repairs: clock /imu +0.001 s"],
    "messages_skipped": {"unused topic": 3},
}


def test_mapping_folder_page_embeds_the_png_and_the_figures(tmp_path: Path) -> None:
    png = _png((200, 10, 10))
    d = _job(tmp_path / "map", {"map.png": png}, MAPPING, config=True)
    r = CliRunner().invoke(app, ["report", str(d)])
    assert r.exit_code == 0, r.output
    page = (d / "report.html").read_text()
    assert base64.b64encode(png).decode() in page
    assert re.search(r"scans_used</th><td class=\"num\">151<", page)
    assert "3.71234" in page and "0% of the scan stamps come in bursts" in page
    assert "sensor repairs: clock /imu" in page and "resolution: 0.05" in page
    assert "unused topic" in page
    assert "http" not in page.replace("http-equiv", "")  # nothing fetched from elsewhere


def test_localization_and_navigation_folders_show_what_they_have(tmp_path: Path) -> None:
    loc = _job(
        tmp_path / "loc",
        {"localization.png": _png((0, 0, 255)), "odometry.png": _png((0, 255, 0))},
        {"method": "amcl", "ate_rmse": 0.0421, "warnings": []},
        config=False,
    )
    page = write_run_report(loc).read_text()
    assert page.count("data:image/png;base64,") == 2
    assert "ate_rmse" in page and "0.0421" in page and "config.yaml</h2>" not in page
    nav = _job(tmp_path / "nav", {"path.png": _png((9, 9, 9))}, None, config=False)
    page = write_run_report(nav, tmp_path / "nav.html").read_text()
    assert "path.png" in page and "no report.json" in page


def test_html_special_characters_are_escaped() -> None:
    sections = dict(report_sections({"input": "<script>x</script>", "warnings": ["a & b"]}))
    assert "<script>" not in sections["Summary"] and "&lt;script&gt;" in sections["Summary"]
    assert "a &amp; b" in sections["Warnings"]


def test_a_folder_that_is_not_a_job_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not a surveyor job folder"):
        write_run_report(tmp_path)
    r = CliRunner().invoke(app, ["report", str(tmp_path / "missing")])
    assert r.exit_code == 2 and "not a folder" in r.output
