"""Mutation fuzzing of every reader (issue #19): >= 10,000 inputs per reader, 0 uncaught
exceptions and 0 hangs expected; writes the ``## Fuzzing (bench-fuzz)`` section of RESULTS.md.

The fuzzer and the readers' seed inputs are in ``tests/fuzz_support.py`` and
``tests/fuzz_seeds.py`` (``tests/test_fuzz_readers.py`` runs a few hundred inputs per reader
in CI). Findings are shrunk and printed with the input that causes them.
"""

from __future__ import annotations

import argparse
import datetime as dt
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
]


def _report(stats: list[Stats], total: float, inputs: int, seed: int) -> str:
    lines = [
        f"Command: `make bench-fuzz` (`{Path(sys.executable).name} benchmarks/bench_fuzz.py "
        f"--inputs {inputs} --seed {seed}`); {dt.date.today().isoformat()}, "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        "one core.",
        "",
        "A seeded byte mutator (bit flips, random bytes, insertions, deletions, truncation, "
        "chunk duplication, interesting integers, splicing of two seeds, and for text formats "
        "token replacement with nan/inf/huge/empty/non-UTF-8 tokens) over small valid seed "
        "files built in code; each input goes through the reader's public entry point (logs: "
        "`LogSource` streaming every supported topic through the sensors layer). OK means a "
        "result or a typed `SurveyorError`; anything else is an uncaught exception; an input "
        f"taking > {HANG_SECONDS:g} s is a hang.",
        "",
        "| reader | entry point | inputs | results | typed errors | uncaught exceptions "
        "| hangs | time s | inputs/s |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for s in stats:
        t = TARGETS[s.reader]
        lines.append(
            f"| {s.reader} | {t.entry} | {s.inputs} | {s.results} | {s.typed_errors} "
            f"| {s.exceptions} | {s.hangs} | {s.seconds:.1f} | {s.inputs / s.seconds:.0f} |"
        )
    n = sum(s.inputs for s in stats)
    exc = sum(s.exceptions for s in stats)
    hangs = sum(s.hangs for s in stats)
    lines += [
        f"| **all** | | **{n}** | | | **{exc}** | **{hangs}** | {total:.1f} | |",
        "",
        "Bugs found by the fuzzer and fixed (before this run):",
        "",
        *[f"- {b}" for b in FIXED],
        "",
        "Not covered: SDF worlds — surveyor has no SDF reader (the simulator's worlds are built "
        "in code, `surveyor.sim.worlds`), so there is nothing to fuzz.",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--inputs", type=int, default=10_000, help="inputs per reader")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", default=None, help="readers to fuzz (default: all)")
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
                small = shrink(TARGETS[name], Path(tmp) / name / TARGETS[name].filename, f)
                print(f"    {f.kind} at {f.where}: {f.message}\n    input: {small!r}")
    total = time.perf_counter() - t0
    failed = sum(s.finding_inputs for s in stats)
    print(f"{sum(s.inputs for s in stats)} inputs, {failed} failures, {total:.1f} s")
    if not args.no_write and args.only is None:
        write_section(SECTION, _report(stats, total, args.inputs, args.seed))
        print(f"updated {RESULTS}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
