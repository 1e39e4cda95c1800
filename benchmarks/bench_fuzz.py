"""Mutation fuzzing of every reader (issue #19): >= 10,000 inputs per reader, 0 uncaught
exceptions and 0 hangs expected; writes the ``## Fuzzing (bench-fuzz)`` section of RESULTS.md.

The fuzzer and the readers' seed inputs are in ``tests/fuzz_support.py`` and
``tests/fuzz_seeds.py`` (``tests/test_fuzz_readers.py`` runs a few hundred inputs per reader
in CI). Findings are shrunk and printed with the input that causes them.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

from results_file import RESULTS, write_section

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for ``tests.*``

from tests.fuzz_seeds import TARGETS  # noqa: E402
from tests.fuzz_support import HANG_SECONDS, Stats, fuzz, shrink  # noqa: E402

SECTION = "## Fuzzing (bench-fuzz)"
# Per-reader figures of the last run (``--only`` re-runs some readers and keeps the others').
STATS_FILE = Path(__file__).resolve().parent / "out" / "fuzz_stats.json"

# Found by this fuzzer and fixed in the readers (the regression tests in
# tests/test_fuzz_readers.py hold the smallest crashing inputs).
FIXED = [
    "g2o (`read_g2o`): a file whose every VERTEX/EDGE row is skipped -> `IndexError` in "
    "`_chain_guess`; now `InputError` (no valid records, all skipped)",
    "g2o: a vertex/edge id beyond int64 -> `OverflowError` building the id array; now the row "
    "is skipped and counted",
    "map YAML (`read_map`): not UTF-8 -> `UnicodeDecodeError`; a YAML timestamp that is no "
    "date (`2001-02-30`) -> `ValueError`; deep nesting -> `RecursionError`; `negate: .inf` -> "
    "`OverflowError`; all now `InputError`",
    "PGM (`read_pgm`/`read_map`): a P2 raster token that is no integer, an odd byte count for "
    "16-bit P5 -> `ValueError` from numpy; now `InputError`",
    "map image through pillow (`read_map`): pillow's `ValueError`s (PPM header with maxval 0, "
    "token too long, not enough image data) -> now `InputError` (cannot read image)",
    "config YAML (`load_config`: map, odometry, sim configs): not UTF-8 -> "
    "`UnicodeDecodeError`; bad YAML date -> `ValueError`; deep nesting -> `RecursionError`; "
    "all now `ConfigError`",
    "ROS 2 bag `metadata.yaml` (`RosbagReader`, through `LogSource`): a topic name or type that "
    "YAML reads as no string (`name: .inf`) or a message count that is no integer "
    "(`message_count:`) -> `TypeError` in `topics()`; now `InputError` on open",
    "CARMEN (`CarmenReader`, through `LogSource`): hangs (> 2 s; 12 s measured) on a time stamp "
    "of 1e20 s: a float that size cannot tell instants 0.01 s apart and the sensors layer's "
    "100 Hz virtual-IMU grid crawled across one rounding step; stamps beyond +-2^32 s (ROS "
    "time's range) now skip their line as damaged (the rover `.dat` reader too)",
]


def _row(s: Stats, seed: int) -> dict[str, object]:
    return {
        "inputs": s.inputs, "results": s.results, "typed_errors": s.typed_errors,
        "exceptions": s.exceptions, "hangs": s.hangs, "seconds": round(s.seconds, 1),
        "date": dt.date.today().isoformat(), "seed": seed,
    }  # fmt: skip


def _report(rows: dict[str, dict], inputs: int) -> str:
    rerun = sorted({r["date"] for r in rows.values()})
    lines = [
        f"Command: `make bench-fuzz` (`benchmarks/bench_fuzz.py --inputs {inputs}`); "
        f"{', '.join(rerun)}; {platform.machine()}, Python {platform.python_version()}, one "
        "process on a shared 2-core machine (load average 5-7 during the run: the rates below "
        "are about half of an idle core's).",
        "",
        "A seeded byte mutator (bit flips, random bytes, insertions, deletions, truncation, "
        "chunk duplication, interesting integers, splicing of two seeds, and for text formats "
        "token replacement with nan/inf/huge/empty/non-UTF-8 tokens) over small valid seed "
        "files built in code (`tests/fuzz_seeds.py`); each input goes through the reader's "
        "public entry point (logs: `LogSource` streaming every supported topic through the "
        "sensors layer). OK means a result or a typed `SurveyorError`; anything else is an "
        f"uncaught exception; an input taking > {HANG_SECONDS:g} s is a hang. CI "
        "(`tests/test_fuzz_readers.py`) runs 120-400 inputs per reader with another seed.",
        "",
        "| reader | entry point | inputs | results | typed errors | uncaught exceptions "
        "| hangs | time s | inputs/s |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {TARGETS[name].entry} | {r['inputs']} | {r['results']} "
            f"| {r['typed_errors']} | {r['exceptions']} | {r['hangs']} | {r['seconds']:.1f} "
            f"| {r['inputs'] / max(r['seconds'], 1e-9):.0f} |"
        )
    n = sum(r["inputs"] for r in rows.values())
    exc = sum(r["exceptions"] for r in rows.values())
    hangs = sum(r["hangs"] for r in rows.values())
    total = sum(r["seconds"] for r in rows.values())
    lines += [
        f"| **all** | | **{n}** | | | **{exc}** | **{hangs}** | {total:.1f} | |",
        "",
        "Bugs found by the fuzzer and fixed (before this run):",
        "",
        *[f"- {b}" for b in FIXED],
        "",
        "Not fuzzed: `surveyor info` (`inspect_log`), which reads logs through the same readers.",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--inputs", type=int, default=10_000, help="inputs per reader")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--only",
        nargs="*",
        default=None,
        help="readers to re-run (the others keep their last"
        " figures, from benchmarks/out/fuzz_stats.json)",
    )
    ap.add_argument("--no-write", action="store_true", help="do not update RESULTS.md")
    args = ap.parse_args()
    names = args.only or list(TARGETS)
    stats: list[Stats] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="surveyor-fuzz-") as tmp:
        for name in names:
            s = fuzz(TARGETS[name], Path(tmp), args.inputs, seed=args.seed)
            stats.append(s)
            print(
                f"{name:16s} {s.inputs:6d} inputs  {s.results:6d} results  {s.typed_errors:6d} "
                f"typed  {s.exceptions} exceptions  {s.hangs} hangs  {s.seconds:6.1f} s",
                flush=True,
            )
            for f in s.findings.values():
                path = Path(tmp) / name / TARGETS[name].filename
                small = f.data if f.kind == "hang" else shrink(TARGETS[name], path, f)
                print(f"    {f.kind} at {f.where}: {f.message}\n    input: {small!r}")
    total = time.perf_counter() - t0
    failed = sum(s.finding_inputs for s in stats)
    print(f"{sum(s.inputs for s in stats)} inputs, {failed} failures, {total:.1f} s")
    if not args.no_write:
        rows = json.loads(STATS_FILE.read_text()) if args.only and STATS_FILE.exists() else {}
        rows.update({s.reader: _row(s, args.seed) for s in stats})
        rows = {name: rows[name] for name in TARGETS if name in rows}
        STATS_FILE.parent.mkdir(exist_ok=True)
        STATS_FILE.write_text(json.dumps(rows, indent=1))
        write_section(SECTION, _report(rows, args.inputs))
        print(f"updated {RESULTS}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
