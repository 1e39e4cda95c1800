"""One self-contained HTML page of a run: its figures (PNG, embedded as base64), its report as
tables and its configuration; no external file, script or style sheet.

The report's layout: the top-level numbers, strings and booleans in one table; ``warnings``
as a list; the profile (``profile``, ``profile_reasons``, ``profile_keys``) in its own table;
every other top-level object as a table of its keys (deeper values as compact JSON).
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Sequence
from typing import Any

_STYLE = """
body { font-family: sans-serif; margin: 2em; color: #222; max-width: 1100px; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: left; vertical-align: top;
  font-size: 0.9em; }
th { background: #f0f0f0; } td.num { text-align: right; font-family: monospace; }
img { max-width: 100%; border: 1px solid #ddd; } figure { margin: 1em 0; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.warn { color: #a60; }
"""
_PROFILE_KEYS = ("profile", "profile_reasons", "profile_keys")


def _esc(value: object) -> str:
    return html.escape(str(value), quote=True)


def _cell(value: object) -> str:
    if isinstance(value, bool) or value is None:
        return f"<td>{_esc(value)}</td>"
    if isinstance(value, int):
        return f'<td class="num">{value}</td>'
    if isinstance(value, float):
        return f'<td class="num">{value:.6g}</td>'
    if isinstance(value, str):
        return f"<td>{_esc(value)}</td>"
    return f"<td><code>{_esc(json.dumps(value, default=str))}</code></td>"


def key_table(rows: Sequence[tuple[str, object]]) -> str:
    """A two-column table: key, value."""
    body = "".join(f"<tr><th>{_esc(k)}</th>{_cell(v)}</tr>" for k, v in rows)
    return f"<table>{body}</table>"


def _is_scalar(v: object) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def report_sections(report: dict[str, Any]) -> list[tuple[str, str]]:
    """``(title, HTML)`` of each part of a ``report.json``, in the order shown."""
    out: list[tuple[str, str]] = []
    scalars = [(k, v) for k, v in report.items() if _is_scalar(v) and k not in _PROFILE_KEYS]
    if scalars:
        out.append(("Summary", key_table(scalars)))
    warnings = report.get("warnings")
    if isinstance(warnings, list):
        items = "".join(f'<li class="warn">{_esc(w)}</li>' for w in warnings)
        out.append(("Warnings", f"<ul>{items}</ul>" if warnings else "<p>none</p>"))
    profile = [(k, report[k]) for k in _PROFILE_KEYS if k in report]
    if profile:
        reasons = report.get("profile_reasons")
        rows = [(k, v) for k, v in profile if k != "profile_reasons"]
        part = key_table(rows)
        if isinstance(reasons, list):
            part += "<ul>" + "".join(f"<li>{_esc(r)}</li>" for r in reasons) + "</ul>"
        elif reasons is not None:
            part += f"<p>{_esc(reasons)}</p>"
        out.append(("Profile", part))
    for k, v in report.items():
        if k == "warnings" or k in _PROFILE_KEYS or _is_scalar(v):
            continue
        if isinstance(v, dict):
            out.append((k, key_table(list(v.items())) if v else "<p>empty</p>"))
        else:
            out.append((k, key_table([(k, v)])))
    return out


def render_report_html(
    title: str,
    images: Sequence[tuple[str, bytes]],
    report: dict[str, Any] | None,
    config_text: str | None,
    files: Sequence[str] = (),
) -> str:
    """The page: ``images`` as ``(name, PNG bytes)``, the report's tables, the config text and
    the list of the folder's ``files``."""
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{_esc(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{_esc(title)}</h1>",
    ]
    if report is not None:
        for name, body in report_sections(report):
            parts.append(f"<h2>{_esc(name)}</h2>{body}")
    else:
        parts.append("<p>no report.json: the run did not finish</p>")
    for name, data in images:
        b64 = base64.b64encode(data).decode("ascii")
        parts.append(
            f"<h2>{_esc(name)}</h2><figure><img alt='{_esc(name)}' "
            f"src='data:image/png;base64,{b64}'></figure>"
        )
    if config_text is not None:
        parts.append(f"<h2>config.yaml</h2><pre>{_esc(config_text)}</pre>")
    if files:
        parts.append("<h2>Files</h2><ul>" + "".join(f"<li>{_esc(f)}</li>" for f in files))
        parts.append("</ul>")
    parts.append("</body></html>")
    return "\n".join(parts)
