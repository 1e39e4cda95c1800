"""What a damaged or truncated log cost a job, in one line: how many messages were skipped
and why, the reader's own words about the damage, and the time span the scans read cover
(everything after a truncation is lost, so that span is what the products stand on)."""

from __future__ import annotations

from collections.abc import Sequence

from surveyor.io.read_report import ReadReport


def read_loss(
    report: ReadReport, scan_topic: str, scan_stamps: Sequence[float], listed: int
) -> str:
    """One line, or "" when the reader skipped nothing. ``listed`` is the scan count the log's
    index gives (-1 when unknown)."""
    skipped = report.total_skipped
    if not skipped:
        return ""
    why = ", ".join(f"{n} {r}" for r, n in report.skipped.most_common())
    noun = "message" if skipped == 1 else "messages"
    line = f"{skipped} {noun} skipped ({why})"
    details = list(dict.fromkeys(report.problems))[:2]  # the same damage met in several passes
    if details:
        line += ": " + "; ".join(details)
    if scan_stamps:
        first, last = min(scan_stamps), max(scan_stamps)
        line += (
            f"; the {len(scan_stamps)} scans read on {scan_topic} cover {last - first:.1f} s "
            f"({first:.3f} .. {last:.3f})"
        )
    else:
        line += f"; no scan on {scan_topic} could be read"
    if listed > len(scan_stamps):
        line += f"; the log's index lists {listed} scans: {listed - len(scan_stamps)} lost"
    return line
