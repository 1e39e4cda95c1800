"""The robustness suite: SLAM with the single default configuration on logs made harder than
the ones it was tuned on, each scored against a truth.

- CARMEN corrected logs (about one scan per metre) as they are, with perfect odometry, and with
  that odometry replaced by a seeded corruption of the corrected motion (2 % scale, 0.5°/m
  heading bias, 5 % translation noise, 5 % + 0.005 rad/m rotation noise; two seeds each) —
  truth: the corrected poses, scored as ATE at the scanner (scans paired in file order);
- the aces corrected log with every stamp written as 0 — it must map in file order;
- the three Freiburg benchmark bags thinned to 1.2 Hz with three stretches cut out (30, 90 and
  200 s), and with the laser moved 0.2 m ahead of base_link — truth: their relations at the
  scanner, as a ratio to the full-rate run on the same relations;
- simulated runs with known ground truth (``robustness_sim``): 270°, 240° and 180° scanners, a
  low beam count, a short range in an open yard, laser only — written to their own section,
  ``## Robustness suite, simulated cases (bench-robustness)``, so ``--only sim`` keeps the rest.

Every map is also compared with a reference map (the corrected poses' map for CARMEN logs, the
full-rate run's map for the bags) by ``surveyor compare-maps``: a doubled or rotated corridor
puts walls far from the reference's. Replaces the ``## Robustness suite (bench-robustness)``
section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from bench_cli import load_average, run_surveyor
from results_file import write_section
from robustness_sim import SECTION as SIM_SECTION
from robustness_sim import sim_body, sim_specs

from surveyor.eval.ate import ate_in_order
from surveyor.eval.choices import Alignment
from surveyor.eval.relation_metric import relation_errors
from surveyor.io.carmen_variant import read_flaser_poses, write_carmen_variant
from surveyor.io.relations_file import read_relations
from surveyor.io.tum import read_tum
from surveyor.pipelines.log_variants import LogVariant, write_log_variant
from surveyor.sim.odometry_corruption import OdometryCorruption, corrupt_trajectory

SECTION = "## Robustness suite (bench-robustness)"
OUT = Path(__file__).resolve().parent / "out" / "robustness"
# name: (file stem in carmen/, better of open_karto and GMapping on the corrupted log, m)
CARMEN = {
    "intel": ("intel", 0.072),
    "aces": ("aces", 0.57),
    "csail": ("csail", 0.14),
    "fr079": ("freiburg-079", 0.065),
}
BAGS = ("intel", "aces", "fr079")
SEEDS = (1, 2)
THIN_HZ = 1.2
CUT_LENGTHS = (30.0, 90.0, 200.0)  # s, cut at 1/4, 1/2 and 3/4 of the log
LEVER_ARM = 0.2  # m
PERFECT_MUST = 0.05  # m ATE, corrected logs with their own odometry
GOAL = 0.10  # m ATE, corrupted odometry
THIN_MUST, LEVER_MUST = 2.0, 1.1  # ratios to the full-rate relation error
KNOWN_MUST = 0.8  # share of the map's known area within 0.1 m of the reference's known area


@dataclass
class Run:
    name: str
    log: Path
    out: Path
    args: tuple[str, ...] = ()
    wall: float = 0.0
    report: dict[str, object] = field(default_factory=dict)


def map_run(run: Run) -> Run:
    _, run.wall = run_surveyor("map", str(run.log), "-o", str(run.out), "--quiet", *run.args)
    run.report = json.loads((run.out / "report.json").read_text())
    return run


def run_all(runs: list[Run], workers: int) -> None:
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for r in pool.map(map_run, runs):
            print(f"  {r.name}: {r.wall:.0f} s, profile {r.report.get('profile')}", flush=True)


def consistency(reference: Path, mapped: Path) -> tuple[float, float, float]:
    """(share of ``mapped``'s known area within 0.1 m of the reference's known area, the share
    the reference knows exactly, p95 distance of its walls to the reference's walls in m) after
    alignment: a doubled or turned corridor lies where the reference knows nothing."""
    out, _ = run_surveyor(
        "compare-maps", str(reference / "map.yaml"), str(mapped / "map.yaml"), "--json"
    )
    c = json.loads(out)
    return (
        float(c["b_known_near_a"]),
        float(c["b_known_in_a"]),
        float(c["distance_b_to_a_p95_m"]),
    )


# --- CARMEN cases ---------------------------------------------------------------------------


def carmen_truth(data: Path, stem: str) -> tuple[Path, np.ndarray]:
    src = data / "carmen" / f"{stem}-corrected.log.gz"
    return src, read_flaser_poses(src)[1]


def scanner_ate(out: Path, truth: np.ndarray) -> tuple[float, float]:
    """(mean, RMSE) ATE in m of ``out``'s scan poses against ``truth`` (SE(2) fit), the scans
    paired in file order (the logs' stamps can be coarse or zero, the order is not)."""
    s = ate_in_order(read_tum(out / "scan_poses.tum"), truth, Alignment.SE2).summary()
    return float(s["ate_mean_m"]), float(s["ate_rmse_m"])


def carmen_runs(data: Path) -> tuple[list[Run], dict[str, np.ndarray]]:
    cases = OUT / "cases"
    cases.mkdir(parents=True, exist_ok=True)
    runs: list[Run] = []
    truths: dict[str, np.ndarray] = {}
    for name, (stem, _peer) in CARMEN.items():
        src, truth = carmen_truth(data, stem)
        truths[name] = truth
        runs.append(
            Run(f"reference/{name}", src, OUT / "reference" / name, ("--method", "odometry"))
        )
        runs.append(Run(f"perfect/{name}", src, OUT / "perfect" / name))
        for seed in SEEDS:
            log = cases / f"{name}-corrupt-s{seed}.log"
            write_carmen_variant(src, log, corrupt_trajectory(truth, OdometryCorruption(), seed))
            runs.append(Run(f"corrupt/{name}/s{seed}", log, OUT / "corrupt" / f"{name}-s{seed}"))
    zero = cases / "aces-zero-stamps.log"
    write_carmen_variant(data / "carmen" / "aces-corrected.log.gz", zero, zero_stamps=True)
    runs.append(Run("zero/aces", zero, OUT / "zero" / "aces"))
    return runs, truths


def trial_cell(report: dict) -> str:
    """The odometry-led trial's verdict: closures per search of the odometry-led map against
    the scan-matched one (at the scan it was abandoned at, if it was)."""
    t = report.get("odometry_led_trial")
    if not t:
        return "—"
    led, matched = t["odometry_led"]["rate"], t["scan_matched"]["rate"]
    if t["abandoned_after_scans"] is not None:
        by_then = t["scan_matched_by_then"]["rate"]
        return f"abandoned after {t['abandoned_after_scans']} scans ({led:.1%} vs {by_then:.1%})"
    kept = "led kept" if t["kept"] == "odometry_led" else "matched kept"
    return f"{kept} ({led:.1%} vs {matched:.1%})"


def carmen_table(runs: dict[str, Run], truths: dict[str, np.ndarray]) -> list[str]:
    rows = [
        "| log | odometry | profile | odometry-led trial | ATE mean (m) | ATE RMSE (m) | "
        "target (m) | known in ref. | exactly | walls p95 (m) | loop closures | wall (s) |",
        "|---|---|---|---|---:|---:|---|---:|---:|---:|---:|---:|",
    ]
    misses: list[str] = []
    for name, (_stem, peer) in CARMEN.items():
        ref = runs[f"reference/{name}"].out
        keys = [(f"perfect/{name}", "perfect", f"≤ {PERFECT_MUST}")]
        keys += [
            (f"corrupt/{name}/s{s}", f"corrupted, seed {s}", f"≤ {peer} (peer), goal ≤ {GOAL}")
            for s in SEEDS
        ]
        if name == "aces":
            keys.append(("zero/aces", "perfect, stamps all 0", f"≤ {PERFECT_MUST}"))
        for key, what, target in keys:
            r = runs[key]
            mean, rmse = scanner_ate(r.out, truths[name])
            known, exact, p95 = consistency(ref, r.out)
            limit = PERFECT_MUST if what.startswith("perfect") else peer
            if mean > limit:
                misses.append(f"{key} {mean:.3f} m > {limit}")
            if known < KNOWN_MUST:
                misses.append(f"{key} known in reference {known:.2f} < {KNOWN_MUST}")
            rows.append(
                f"| {name} | {what} | {r.report.get('profile') or 'none'} | "
                f"{trial_cell(r.report)} | {mean:.3f} | "
                f"{rmse:.3f} | "
                f"{target} | {known:.2f} | {exact:.2f} | {p95:.3f} | "
                f"{r.report.get('loop_closure_constraints')} | {r.wall:.0f} |"
            )
    zero = runs["zero/aces"].report
    rows.append("")
    rows.append(
        f"All-zero stamps (aces): {zero.get('scans_used')} of {len(truths['aces'])} scans mapped; "
        "the report says: "
        f"{next((p for p in zero.get('problems', []) if 'stamped 0' in str(p)), 'nothing')}"
    )
    return rows + [""] + _verdict(misses)


# --- bag cases ------------------------------------------------------------------------------


def bag_runs(data: Path) -> list[Run]:
    cases = OUT / "cases"
    cases.mkdir(parents=True, exist_ok=True)
    runs: list[Run] = []
    for name in BAGS:
        src = data / "slam2d" / f"{name}.sort.bag"
        span = _span(src)
        cuts = tuple((span * (k + 1) / 4, n) for k, n in enumerate(CUT_LENGTHS))
        thin = cases / f"{name}-thin.mcap"
        write_log_variant(src, thin, LogVariant(scan_rate_hz=THIN_HZ, cuts=cuts))
        lever = cases / f"{name}-lever.mcap"
        write_log_variant(src, lever, LogVariant(lever_arm=LEVER_ARM))
        runs.append(Run(f"full/{name}", src, OUT / "full" / name))
        runs.append(Run(f"thin/{name}", thin, OUT / "thin" / name))
        runs.append(Run(f"lever/{name}", lever, OUT / "lever" / name))
    return runs


def _span(log: Path) -> float:
    out, _ = run_surveyor("info", str(log), "--json")
    topics = json.loads(out)["topics"]
    return max(float(t.get("span_s") or 0.0) for t in topics)


def relations_on(out: Path, rel_path: Path, kept: np.ndarray) -> float:
    """Mean relation translation error at the scanner over the relations whose both scans
    are among ``kept`` stamps."""
    rel = read_relations(rel_path)

    def have(t: np.ndarray) -> np.ndarray:
        i = np.clip(np.searchsorted(kept, t), 1, len(kept) - 1)
        return np.minimum(np.abs(kept[i] - t), np.abs(kept[i - 1] - t)) < 1e-3

    ok = have(rel.t1) & have(rel.t2)
    rel = type(rel)(rel.t1[ok], rel.t2[ok], rel.motion[ok])
    err = relation_errors(read_tum(out / "scan_poses.tum"), rel)
    return float(err.trans.mean())


def bag_table(runs: dict[str, Run], data: Path) -> list[str]:
    rows = [
        "| log | variant | profile | odometry-led trial | scans | rel. error (m) | "
        "full rate, same relations (m) | "
        "ratio | must | known in ref. | exactly | walls p95 (m) | wall (s) |",
        "|---|---|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    misses: list[str] = []
    for name in BAGS:
        rel = data / "slam2d" / f"{name}.relations"
        full = runs[f"full/{name}"]
        for variant, must in (("thin", THIN_MUST), ("lever", LEVER_MUST)):
            r = runs[f"{variant}/{name}"]
            kept = np.sort(read_tum(r.out / "scan_poses.tum").stamps)
            err = relations_on(r.out, rel, kept)
            base = relations_on(full.out, rel, kept)
            known, exact, p95 = consistency(full.out, r.out)
            ratio = err / base
            if ratio > must:
                misses.append(f"{variant}/{name} ratio {ratio:.2f} > {must}")
            if known < KNOWN_MUST:
                misses.append(f"{variant}/{name} known in reference {known:.2f} < {KNOWN_MUST}")
            what = (
                f"{THIN_HZ} Hz, cuts {'/'.join(f'{c:g}' for c in CUT_LENGTHS)} s"
                if variant == "thin"
                else f"laser {LEVER_ARM} m ahead"
            )
            rows.append(
                f"| {name} | {what} | {r.report.get('profile') or 'none'} | "
                f"{trial_cell(r.report)} | "
                f"{r.report.get('scans_used')} | "
                f"{err:.4f} | {base:.4f} | {ratio:.2f} | ≤ {must} | {known:.2f} | {exact:.2f} | "
                f"{p95:.3f} | "
                f"{r.wall:.0f} |"
            )
    return rows + [""] + _verdict(misses)


def _verdict(misses: list[str]) -> list[str]:
    if not misses:
        return ["Every case meets its target."]
    return ["Missed: " + "; ".join(misses) + "."]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--only", choices=("carmen", "bags", "sim"), default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    if args.only != "sim" and not (args.data / "carmen").is_dir():
        sys.exit(f"no real data under {args.data}")
    load0 = load_average()
    body: list[str] = [
        "Command: `make bench-robustness` (`.venv/bin/python benchmarks/bench_robustness.py "
        "--data ../shared/data`).  ",
        f"Date: {dt.date.today()}; Python {sys.version.split()[0]}, 2 cores, {args.workers} runs "
        "at a time "
        f"(1-min load average {load0} at the start, LOAD_END at the end). One default "
        "configuration; "
        "the profile column is what `surveyor map` chose from the log.",
        "",
    ]
    if args.only in (None, "carmen"):
        runs, truths = carmen_runs(args.data)
        run_all(runs, args.workers)
        body += [
            "**CARMEN corrected logs** (`../shared/data/carmen/*-corrected.log.gz`): ATE at the "
            "scanner "
            "against the corrected poses, SE(2)-aligned, scans paired in file order. Map "
            "consistency against the corrected poses' map (`surveyor map --method odometry` of "
            "the corrected log), by `surveyor compare-maps`: known in ref. is the share of the "
            "map's known area within 0.1 m of the reference's known area (`b_known_near_a`: a "
            "corridor mapped twice or turned lies metres from anything the reference knows, "
            "while the one-cell-wide fans of rays through doors and windows miss each other by "
            f"a cell in two maps of one building), must ≥ {KNOWN_MUST}; exactly is the share "
            "the reference knows itself (`b_known_in_a`); walls p95 is the "
            "95th percentile distance of the map's walls to the reference's (information: "
            "it leaves out what lies outside the reference's known area). Odometry-led trial: "
            "loop closures per search of the map made again with local SLAM led by odometry "
            "against the scan-matched map's (at the scan the trial was abandoned at, if it "
            "was); the profile says which map was kept.",
            "",
            *carmen_table({r.name: r for r in runs}, truths),
            "",
        ]
    if args.only in (None, "bags"):
        runs_b = bag_runs(args.data)
        run_all(runs_b, args.workers)
        body += [
            "**Freiburg bags** (`../shared/data/slam2d/*.sort.bag`): mean relation translation "
            "error at "
            "the scanner over the relations whose two scans the variant kept, against the "
            "full-rate run "
            "on the same relations; map consistency (known in ref. within 0.1 m, must ≥ "
            f"{KNOWN_MUST}; exactly; walls p95) against the full-rate run's map; the "
            "odometry-led trial as in the table above.",
            "",
            *bag_table({r.name: r for r in runs_b}, args.data),
            "",
        ]
    if args.only != "sim":
        text = "\n".join(body).replace("LOAD_END", load_average())
        write_section(SECTION, text)
        print(text)
    if args.only in (None, "sim"):
        sim_load0 = load_average()
        runs_s = [Run(*spec) for spec in sim_specs(OUT)]
        run_all(runs_s, args.workers)
        logs = {r.name: r.log for r in runs_s}
        loads = (sim_load0, load_average())
        sim_text = "\n".join(sim_body({r.name: r for r in runs_s}, logs, args.workers, loads))
        write_section(SIM_SECTION, sim_text)
        print(sim_text)


if __name__ == "__main__":
    main()
