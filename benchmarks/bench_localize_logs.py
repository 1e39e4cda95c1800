"""Localization on the Freiburg logs: map the first half, localize the second half in that map.

    .venv/bin/python benchmarks/bench_localize_logs.py --data ../shared/data [--only fr079]
        [--out benchmarks/out/localize_logs] [--fresh] [--no-write]

Issue 14's "real logs" requirement. For each log (intel, aces, fr079), one ``surveyor`` process
per step:

1. ``surveyor map LOG -o OUT/LOG/full`` — the full SLAM run, the reference;
2. ``surveyor map LOG -o OUT/LOG/map --set input.end=H`` — the first half's map, H = half of the
   log's duration (``surveyor info --json``'s ``duration_s``: from the log's first message, the
   origin ``input.end`` and ``--start`` count from);
3. ``surveyor localize OUT/LOG/map LOG --start H`` with ``--method frozen`` and ``--method amcl``,
   each from the first half's last pose (last row of ``map/trajectory.tum``) and with ``--global``.

Scores: the relation metric (Kümmerle et al.; ``surveyor.eval.relation_metric``) over the
relations of ``LOG.relations`` whose two stamps lie inside the localized span, for the
localization run and for the full SLAM run on exactly those relations, both at the scanner
(``scan_poses.tum``; ``trajectory.tum`` at base_link for both when a run writes no scanner poses);
the target is a ratio ≤ 1.5. Per run also: wall time and real-time factor (``report.json``),
AMCL's lost / recovered events and travel until convergence, the frozen-map global search's fix,
and how far each run is from the frozen known-pose run (median, max, when it first leaves it by
more than 0.5 m): a cross-check in the first half's map frame. A second table scores the same
runs on the relations whose two ends lie on cells the first half's map knows (the full run's
positions looked up in that map).

Outputs go to ``OUT`` (git-ignored). A step whose ``report.json`` exists is reused unless
``--fresh``, so a second run only re-scores. Prints everything and replaces the
``## Localization on recorded logs (bench-localize-logs)`` section of ``benchmarks/RESULTS.md``
(unless ``--no-write``); the section lists the logs of this invocation.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from results_file import write_section

from surveyor.core.trajectory import Trajectory
from surveyor.eval.relation_metric import relation_errors
from surveyor.io.map_files import OccupancyMap, read_map
from surveyor.io.relations_file import Relations, read_relations
from surveyor.io.tum import read_tum

SECTION = "## Localization on recorded logs (bench-localize-logs)"
REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = Path("benchmarks/out/localize_logs")
DATASETS = {"intel": "intel", "aces": "aces", "fr079": "fr079"}  # name: file stem
TARGET = 1.5
RUNS = (  # name, method, global
    ("frozen", "frozen", False),
    ("amcl", "amcl", False),
    ("frozen_global", "frozen", True),
    ("amcl_global", "amcl", True),
)


def git(*args: str) -> str:
    proc = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=False)
    return proc.stdout


def src_id(ref: str | None = None) -> str:
    """A hash of the files under src/ (path and blob id): of commit ``ref``, or of the working
    tree as it is (untracked files included; nothing is written to the repository)."""
    if ref is not None:
        rows = [ln.split(None, 3) for ln in git("ls-tree", "-r", ref, "--", "src").splitlines()]
        pairs = sorted((r[3], r[2]) for r in rows if len(r) == 4)
    else:
        listed = git("ls-files", "--cached", "--others", "--exclude-standard", "--", "src")
        paths = sorted(p for p in set(listed.split("\n")) if p and (REPO / p).is_file())
        proc = subprocess.run(
            ["git", "hash-object", "--stdin-paths"],
            cwd=REPO,
            input="\n".join(paths),
            capture_output=True,
            text=True,
            check=False,
        )
        pairs = list(zip(paths, proc.stdout.split(), strict=False))
    return hashlib.sha1("\n".join(f"{p} {b}" for p, b in pairs).encode()).hexdigest()[:12]


def git_state() -> dict[str, Any]:
    """What code ran: HEAD, the src/ files' hash and the src/ files that differ from HEAD."""
    status = git("status", "--porcelain", "--", "src").splitlines()
    return {
        "head": git("rev-parse", "--short", "HEAD").strip(),
        "src_id": src_id(),
        "dirty": sorted(ln[3:] for ln in status),
    }


def describe_code(states: set[tuple[str, str, tuple[str, ...]]]) -> str:
    """The code of each distinct src/ state, named by the commit it equals when one does."""
    commits = git("log", "-n", "50", "--format=%h").split()
    ids = {}
    out = []
    for head, sid, dirty in sorted(states):
        match = next((c for c in commits if ids.setdefault(c, src_id(c)) == sid), None)
        if match is not None:
            out.append(f"src/ as in commit {match}")
        else:
            out.append(f"HEAD {head} + uncommitted changes to {', '.join(dirty)} (src {sid})")
    return "; ".join(out)


def shown(cmd: list[str]) -> str:
    """The command as a user types it (``surveyor ...``)."""
    return " ".join(["surveyor", *cmd])


def surveyor_step(cmd: list[str], out: Path, fresh: bool) -> dict[str, Any]:
    """Run ``surveyor CMD`` writing into ``out`` unless its report.json is there; the report,
    and a sidecar ``bench.json`` (command, process wall time, load, code state) or the failure."""
    meta_path = out / "bench.json"
    if not fresh and (out / "report.json").exists():
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        meta["cached"] = True
        report = json.loads((out / "report.json").read_text())
        return {"report": report, "meta": meta, "command": shown(cmd)}
    if out.exists():
        shutil.rmtree(out)
    print(f"  $ {shown(cmd)}", flush=True)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "surveyor.cli.main", *cmd], capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    log = out.parent / f"{out.name}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text(proc.stdout + proc.stderr)
    meta = {
        "command": shown(cmd),
        "process_wall_s": wall,
        "load_start": load0,
        "load_end": os.getloadavg()[0],
        "when": dt.datetime.now().isoformat(timespec="seconds"),
        "git": git_state(),
        "returncode": proc.returncode,
    }
    if proc.returncode != 0 or not (out / "report.json").exists():
        lines = [ln for ln in (proc.stderr + proc.stdout).strip().splitlines() if ln.strip()]
        meta["error"] = lines[-1] if lines else f"exit {proc.returncode}, no output"
        print(f"  FAILED (exit {proc.returncode}): {meta['error']} — see {log}", flush=True)
        return {"report": None, "meta": meta, "command": shown(cmd)}
    meta_path.write_text(json.dumps(meta, indent=1))
    print(f"  done in {wall:.1f} s", flush=True)
    report = json.loads((out / "report.json").read_text())
    return {"report": report, "meta": meta, "command": shown(cmd)}


def log_duration(log: Path) -> float:
    proc = subprocess.run(
        [sys.executable, "-m", "surveyor.cli.main", "info", str(log), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(json.loads(proc.stdout)["duration_s"])


def last_pose(path: Path) -> np.ndarray:
    """x, y, yaw of the file's last row (file order, as written)."""
    return read_tum(path).se2()[-1]


def inside(rel: Relations, t0: float, t1: float) -> Relations:
    keep = (np.minimum(rel.t1, rel.t2) >= t0) & (np.maximum(rel.t1, rel.t2) <= t1)
    return Relations(rel.t1[keep], rel.t2[keep], rel.motion[keep])


def score(traj: Trajectory, rel: Relations) -> dict[str, Any] | None:
    if len(rel) == 0:
        return None
    e = relation_errors(traj, rel)
    return e.summary() if len(e.trans) else None


def travel_until(traj: Trajectory, stamp: float) -> float:
    t = traj.sorted()
    k = int(np.searchsorted(t.stamps, stamp, side="right"))
    return t.subset(np.arange(max(k, 1))).path_length()


def agreement(
    run: Trajectory, ref: Trajectory, after: float | None, off: float = 0.5
) -> tuple[float, float, float | None] | None:
    """Median and max position difference (m) of ``run`` from ``ref`` at run's stamps from
    ``after`` on (both in the first half's map frame), and the seconds after ``after`` when it
    first exceeds ``off`` (None: never)."""
    if after is None:
        return None
    t = run.sorted()
    sel = t.stamps >= after
    if not sel.any():
        return None
    poses, ok = ref.at(t.stamps[sel])
    if not ok.any():
        return None
    d = np.linalg.norm(t.positions[sel][ok, :2] - poses[ok, :2, 3], axis=1)
    far = np.flatnonzero(d > off)
    left = float(t.stamps[sel][ok][far[0]] - after) if len(far) else None
    return float(np.median(d)), float(d.max()), left


def known_at(occ: OccupancyMap, xy: np.ndarray) -> np.ndarray:
    """Which of the positions (N, 2) lie on known cells of the map."""
    ox, oy, _ = occ.origin
    ix = np.floor((xy[:, 0] - ox) / occ.resolution).astype(int)
    iy = np.floor((xy[:, 1] - oy) / occ.resolution).astype(int)
    inb = (ix >= 0) & (ix < occ.width) & (iy >= 0) & (iy < occ.height)
    known = np.zeros(len(ix), bool)
    known[inb] = occ.known[iy[inb], ix[inb]]
    return known


def covered(rel: Relations, full: Trajectory, occ: OccupancyMap) -> Relations:
    """The relations whose two ends (the full SLAM run's positions there) lie on known cells of
    the first half's map (the full run's frame and the first half's agree to centimetres to
    a metre or so on the first half: see the per-log lines)."""
    p1, ok1 = full.at(rel.t1)
    p2, ok2 = full.at(rel.t2)
    keep = ok1 & ok2 & known_at(occ, p1[:, :2, 3]) & known_at(occ, p2[:, :2, 3])
    return Relations(rel.t1[keep], rel.t2[keep], rel.motion[keep])


def frame_agreement(half: Trajectory, full: Trajectory) -> tuple[float, float]:
    """Median and max distance of the first-half map's poses from the full run's."""
    p, ok = full.at(half.stamps)
    d = np.linalg.norm(half.positions[ok, :2] - p[ok, :2, 3], axis=1)
    return float(np.median(d)), float(d.max())


def run_log(name: str, data: Path, out: Path, fresh: bool) -> dict[str, Any]:
    stem = DATASETS[name]
    log = data / "slam2d" / f"{stem}.sort.bag"
    rel_all = read_relations(data / "slam2d" / f"{stem}.relations")
    root = out / name
    duration = log_duration(log)
    half = round(duration / 2.0, 2)
    print(f"{name}: {duration:.1f} s, first half up to {half} s", flush=True)
    full = surveyor_step(
        ["map", str(log), "-o", str(root / "full"), "--quiet"], root / "full", fresh
    )
    if full["report"] is None:
        raise SystemExit(f"full SLAM run failed on {name}: {full['meta']['error']}")
    mapped = surveyor_step(
        ["map", str(log), "-o", str(root / "map"), "--quiet", "--set", f"input.end={half}"],
        root / "map",
        fresh,
    )
    if mapped["report"] is None:
        raise SystemExit(f"first-half map failed on {name}: {mapped['meta']['error']}")
    x, y, yaw = last_pose(root / "map" / "trajectory.tum")
    pose = f"{x:.4f},{y:.4f},{yaw:.5f}"
    full_scan = read_tum(root / "full" / "scan_poses.tum")
    full_base = read_tum(root / "full" / "trajectory.tum").sorted()
    occ = read_map(root / "map" / "map.yaml")
    frames = frame_agreement(read_tum(root / "map" / "trajectory.tum"), full_base)
    rows, trajs = [], {}
    for run, method, global_ in RUNS:
        start = ["--global"] if global_ else [f"--initial-pose={pose}"]
        cmd = ["localize", str(root / "map"), str(log), "-o", str(root / run)]
        cmd += ["--method", method, *start, "--start", str(half), "--quiet"]
        res = surveyor_step(cmd, root / run, fresh)
        row: dict[str, Any] = {"run": run, "method": method, "global": global_, **res}
        rows.append(row)
        if res["report"] is None:
            continue
        scan_file = root / run / "scan_poses.tum"
        frame = "scanner" if scan_file.exists() else "base_link"
        loc = read_tum(scan_file if frame == "scanner" else root / run / "trajectory.tum")
        trajs[run] = read_tum(root / run / "trajectory.tum")
        ref = full_scan if frame == "scanner" else full_base
        rel = inside(rel_all, float(loc.stamps.min()), float(loc.stamps.max()))
        row.update(frame=frame, relations=len(rel), loc=score(loc, rel), full=score(ref, rel))
        rel_cov = covered(rel, full_base, occ)
        row.update(covered=len(rel_cov), loc_cov=score(loc, rel_cov), full_cov=score(ref, rel_cov))
        row["span"] = (float(loc.stamps.min()), float(loc.stamps.max()))
    for row in rows:
        rep = row["report"]
        if rep is None:
            continue
        if row["method"] == "amcl":
            a = rep.get("amcl") or {}
            events = a.get("events") or []
            row["lost"] = sum(e.get("event") == "lost" for e in events)
            row["recovered"] = sum(e.get("event") == "recovered" for e in events)
            row["conv_m"] = a.get("converged_after_m")
            row["conv_s"] = a.get("converged_after_s")
            row["update_ms"] = (a.get("update_ms_p50"), a.get("update_ms_p95"))
            conv_stamp = None if row["conv_s"] is None else row["span"][0] + row["conv_s"]
        else:
            f = rep.get("frozen") or {}
            row["searches"] = f.get("frozen_searches")
            row["constraints"] = f.get("frozen_constraints")
            row["fixed_at"] = f.get("fixed_at")
            conv_stamp = row["fixed_at"]
            if row["global"] and row["fixed_at"] is not None:
                row["fix_s"] = row["fixed_at"] - row["span"][0]
                row["fix_m"] = travel_until(trajs[row["run"]], row["fixed_at"])
        # Where the run is, against the frozen known-pose run (the reference in the first
        # half's map frame): from the start, or for --global from its convergence / fix.
        if row["run"] != "frozen" and "frozen" in trajs:
            after = conv_stamp if row["global"] else row["span"][0]
            row["agree"] = agreement(trajs[row["run"]], trajs["frozen"], after)
    second = full_base.stamps >= min((r["span"][0] for r in rows if "span" in r), default=np.inf)
    coverage = (
        float(known_at(occ, full_base.positions[second, :2]).mean()) if second.any() else None
    )
    return {
        "name": name,
        "log": str(log),
        "duration": duration,
        "half": half,
        "pose": pose,
        "full": full,
        "map": mapped,
        "rows": rows,
        "coverage": coverage,
        "frames": frames,
        "commands": [full["command"], mapped["command"], *(row["command"] for row in rows)],
        "relations_total": len(rel_all),
    }


def fmt(v: float | None, spec: str, none: str = "—") -> str:
    return none if v is None else format(v, spec)


def pair(s: dict[str, Any] | None, sep: str = " / ") -> str:
    """``trans / rot`` of a relation-error summary."""
    if s is None:
        return "—"
    return f"{s['abs_trans_mean_m']:.4f}{sep}{s['abs_rot_mean_deg']:.3f}"


def print_log(r: dict[str, Any]) -> None:
    for row in r["rows"]:
        if row["report"] is None:
            print(f"  {row['run']:14s} FAILED: {row['meta'].get('error')}")
            continue
        a, b = row["loc"], row["full"]
        ratio = a["abs_trans_mean_m"] / b["abs_trans_mean_m"] if a and b else None
        rep = row["report"]
        print(
            f"  {row['run']:14s} {row['relations']} relations at the {row['frame']}: "
            f"{pair(a, ' m ')}° vs full SLAM {pair(b, ' m ')}° → ratio {fmt(ratio, '.2f')}; "
            f"wall {rep['wall_seconds']:.1f} s ({fmt(rep.get('real_time_factor'), '.1f')}x)"
            + (
                f"; lost {row['lost']} recovered {row['recovered']}, converged after "
                f"{fmt(row['conv_m'], '.1f')} m"
                if row["method"] == "amcl"
                else f"; searches {row['searches']}, fix after {fmt(row.get('fix_s'), '.1f')} s"
            )
            + (
                f"; vs frozen known-pose run median {row['agree'][0]:.3f} m"
                if row.get("agree")
                else ""
            ),
            flush=True,
        )


def table_rows(r: dict[str, Any]) -> list[str]:
    lines = []
    for row in r["rows"]:
        label = row["method"] + (" --global" if row["global"] else "")
        rep = row["report"]
        if rep is None:
            err = str(row["meta"].get("error", "")).replace("|", "\\|")
            lines.append(f"| {r['name']} | {label} | **failed**: {err} |" + " |" * 9)
            continue
        a, b = row["loc"], row["full"]
        ratio = a["abs_trans_mean_m"] / b["abs_trans_mean_m"] if a and b else None
        rot_ratio = a["abs_rot_mean_deg"] / b["abs_rot_mean_deg"] if a and b else None
        verdict = "—" if ratio is None else ("yes" if ratio <= TARGET else "**no**")
        used = f"{a['used']}/{a['missing']}" if a else f"0/{row['relations']}"
        if row["method"] == "amcl":
            conv = fmt(row["conv_m"], ".1f", "never") + " m"
            if row["conv_s"] is not None:
                conv += f" ({row['conv_s']:.0f} s)"
            events = f"{row['lost']} / {row['recovered']}"
        else:
            if row["global"]:
                conv = (
                    "never"
                    if row.get("fix_s") is None
                    else f"{row['fix_m']:.1f} m ({row['fix_s']:.0f} s)"
                )
            else:
                conv = "—"
            events = f"{row['searches']} searches, {row['constraints']} constraints"
        agree = "—"
        if row.get("agree"):
            med, top, left = row["agree"]
            agree = f"{med:.3f} / {top:.2f}" + (
                "" if left is None else f", > 0.5 m from {left:.0f} s"
            )
        lines.append(
            f"| {r['name']} | {label} | {used} | "
            f"{pair(a)} | {pair(b)} | "
            f"{fmt(ratio, '.2f')} / {fmt(rot_ratio, '.2f')} | {verdict} | "
            f"{rep['wall_seconds']:.1f} | {fmt(rep.get('real_time_factor'), '.1f')}x | "
            f"{events} | {conv} | {agree} |"
        )
    return lines


def covered_rows(r: dict[str, Any]) -> list[str]:
    lines = []
    for row in r["rows"]:
        if row["report"] is None:
            continue
        label = row["method"] + (" --global" if row["global"] else "")
        a, b = row["loc_cov"], row["full_cov"]
        ratio = a["abs_trans_mean_m"] / b["abs_trans_mean_m"] if a and b else None
        rot_ratio = a["abs_rot_mean_deg"] / b["abs_rot_mean_deg"] if a and b else None
        verdict = "—" if ratio is None else ("yes" if ratio <= TARGET else "**no**")
        lines.append(
            f"| {r['name']} | {label} | {row['covered']} ({row['relations']}) | {pair(a)} | "
            f"{pair(b)} | {fmt(ratio, '.2f')} / {fmt(rot_ratio, '.2f')} | {verdict} |"
        )
    return lines


def notes(results: list[dict[str, Any]]) -> list[str]:
    """Computed remarks: misses of the target, failures, wrong places, frame fallbacks."""
    miss, wrong, failed, base = [], [], [], []
    for r in results:
        for row in r["rows"]:
            label = f"{r['name']} {row['method']}" + (" --global" if row["global"] else "")
            if row["report"] is None:
                failed.append(f"{label} ({row['meta'].get('error')})")
                continue
            a, b = row["loc"], row["full"]
            if a and b and a["abs_trans_mean_m"] > TARGET * b["abs_trans_mean_m"]:
                miss.append(f"{label} {a['abs_trans_mean_m'] / b['abs_trans_mean_m']:.2f}×")
            if row["global"] and row.get("agree") and row["agree"][0] > 1.0:
                wrong.append(f"{label} ({row['agree'][0]:.1f} m median)")
            if row.get("frame") == "base_link":
                base.append(label)
    out = [
        f"Misses of the {TARGET}× target (all relations): "
        + (", ".join(miss) if miss else "none")
        + "."
    ]
    if failed:
        out.append("Failed runs: " + "; ".join(failed) + ".")
    if wrong:
        out.append(
            "`--global` runs more than 1 m (median) from the frozen known-pose run after they "
            "converged — settled elsewhere than the known-pose run: " + ", ".join(wrong) + "."
        )
    if base:
        out.append(
            "Scored at base_link (no `scan_poses.tum` written), the full SLAM run's "
            "`trajectory.tum` likewise: " + ", ".join(base) + "."
        )
    return [ln for o in out for ln in (o, "")][:-1]


def report(
    results: list[dict[str, Any]], args: argparse.Namespace, load: tuple[float, float]
) -> str:
    only = "" if args.only == list(DATASETS) else " --only " + " ".join(args.only)
    out = "" if args.out == DEFAULT_OUT else f" --out {args.out}"
    metas = [
        row["meta"]
        for r in results
        for row in [{"meta": r["full"]["meta"]}, {"meta": r["map"]["meta"]}, *r["rows"]]
    ]
    states = {
        (m["git"]["head"], m["git"]["src_id"], tuple(m["git"]["dirty"]))
        for m in metas
        if m.get("git", {}).get("src_id")
    }
    whens = sorted(m["when"] for m in metas if m.get("when"))
    loads = [m[k] for m in metas for k in ("load_start", "load_end") if k in m]
    code = describe_code(states)
    lines = [
        "Command: `make bench-localize-logs` (= `.venv/bin/python "
        f"benchmarks/bench_localize_logs.py --data {args.data}{only}{out}`); the runs it makes, "
        "one process at a time, are listed per log below.  ",
        f"Date: {dt.date.today().isoformat()} (runs made {whens[0] if whens else '—'} .. "
        f"{whens[-1] if whens else '—'}); {os.cpu_count()} cores, shared with another "
        "engineer's experiments: 1-min load average "
        + (f"{min(loads):.1f} .. {max(loads):.1f} during the runs" if loads else "not recorded")
        + f" ({load[0]:.1f} / {load[1]:.1f} at the start / end of this scoring pass). "
        f"Code: {code or 'not recorded'}.",
        "",
        "Each log's first half (H = half of `surveyor info`'s `duration_s`, counted from the "
        "log's first message as `input.end` and `--start` are) is mapped with `surveyor map`; "
        "the second half is localized in that map from the first half's last pose (last row of "
        "`map/trajectory.tum`) and again with `--global`. Relation error (mean translation m / "
        "rotation °) over the log's relations with both stamps inside the localized span, "
        "at the scanner (`scan_poses.tum`, which `surveyor localize` writes, as `surveyor map` "
        "does), against the full SLAM run of the whole log (`full/scan_poses.tum`) on exactly "
        f"the same relations. Target (issue 14): translation ratio ≤ {TARGET}. Wall and "
        "real-time factor are `report.json`'s (the job inside the process; start-up excluded). "
        "AMCL: lost / recovered events, travel (odometry) until converged. Frozen: frozen-submap "
        "searches and constraints; with `--global`, travel and time until the global search's fix "
        "(`report.json` `frozen.fixed_at`). Last column: each run's median / max position "
        "difference (base_link) from the frozen known-pose run, from the start (for `--global` "
        "from its convergence / fix on), and when it first exceeds 0.5 m: a cross-check in the "
        "first half's map frame, where a `--global` run that settled in the wrong place shows "
        "(the relation metric, built from relative motions, does not see a wrong place).",
        "",
        "| log | method | relations used/missing | localization (m / °) | full SLAM, same "
        "relations (m / °) | ratio trans / rot | ≤ 1.5 | wall (s) | real-time factor | "
        "AMCL lost / recovered, or frozen searches | converged after | vs frozen known-pose "
        "run, median / max (m) |",
        "|---|---|---|---|---|---|---|---:|---:|---|---|---|",
    ]
    for r in results:
        lines += table_rows(r)
    lines += [
        "",
        "The same on the relations inside the first half's map only: both ends (the full run's "
        "positions there) on cells the first-half map knows. Where the second half goes beyond "
        "that map, a localizer has nothing to match and the full SLAM run has its own loop "
        "closures there.",
        "",
        "| log | method | covered relations (of all) | localization (m / °) | full SLAM (m / °) "
        "| ratio trans / rot | ≤ 1.5 |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        lines += covered_rows(r)
    lines += ["", *notes(results), ""]
    for r in results:
        cov = r["coverage"]
        full = r["full"]["report"]
        lines.append(
            f"{r['name']}: {r['duration']:.1f} s, H = {r['half']} s; full SLAM "
            f"{full['wall_seconds']:.1f} s wall, first-half map "
            f"{r['map']['report']['wall_seconds']:.1f} s; "
            + f"the first-half map's poses are {r['frames'][0]:.3f} m (median) / "
            f"{r['frames'][1]:.2f} m (max) from the full run's; "
            + (
                f"{100 * cov:.0f} % of the second half (the full run's poses) lies on cells the "
                "first half's map knows."
                if cov is not None
                else "coverage not measured (no localization run)."
            )
        )
        lines.append("")
        lines += [f"    {c}" for c in r["commands"]]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--only", nargs="*", choices=list(DATASETS), default=list(DATASETS))
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="run folders (git-ignored)")
    ap.add_argument("--fresh", action="store_true", help="rerun steps whose outputs exist")
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    if not (args.data / "slam2d").is_dir():
        sys.exit(f"{args.data / 'slam2d'} is absent: nothing to benchmark")
    load0 = os.getloadavg()[0]
    results = []
    for name in args.only:
        r = run_log(name, args.data, args.out, args.fresh)
        print_log(r)
        results.append(r)
    body = report(results, args, (load0, os.getloadavg()[0]))
    print(body)
    if not args.no_write:
        write_section(SECTION, body)


if __name__ == "__main__":
    main()
