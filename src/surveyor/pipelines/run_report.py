"""``report.html`` of a finished job folder (mapping, localization, navigation, ...): whatever
it holds of ``*.png``, ``report.json`` and ``config.yaml``, in one self-contained page
(:mod:`surveyor.viz.report_html`)."""

from __future__ import annotations

import json
from pathlib import Path

from surveyor.core.errors import InputError
from surveyor.viz.report_html import render_report_html

REPORT_HTML = "report.html"


def write_run_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """Write the page (default ``FOLDER/report.html``) and return its path."""
    d = Path(folder)
    if not d.is_dir():
        raise InputError(str(d), "not a folder (expected a surveyor job's output folder)")
    pngs = sorted(d.glob("*.png"))
    report_file, config_file = d / "report.json", d / "config.yaml"
    if not pngs and not report_file.is_file() and not config_file.is_file():
        raise InputError(str(d), "no report.json, config.yaml or PNG: not a surveyor job folder")
    report = None
    if report_file.is_file():
        try:
            report = json.loads(report_file.read_text())
        except json.JSONDecodeError as e:
            raise InputError(str(report_file), f"not valid JSON: {e}") from None
        if not isinstance(report, dict):
            raise InputError(str(report_file), "expected a JSON object")
    config = config_file.read_text() if config_file.is_file() else None
    files = sorted(p.name for p in d.iterdir() if p.name != REPORT_HTML)
    images = [(p.name, p.read_bytes()) for p in pngs]
    page = render_report_html(f"surveyor run: {d.resolve().name}", images, report, config, files)
    target = Path(out) if out is not None else d / REPORT_HTML
    target.write_text(page, encoding="utf-8")
    return target
