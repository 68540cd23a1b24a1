"""The batch runner's goals (issue 11), measured: resume after kill -9, Ray against the local pool, and the
thesis's Table 4.6 sweep; writes results/batch-runner.md and .json.

Run from the project root:

    python benchmarks/batch_runner.py                      # every check
    python benchmarks/batch_runner.py --check resume       # one of: resume, ray, table-4-6
    python benchmarks/batch_runner.py --report-only        # rebuild the .md from the JSON

- resume: the quickstart scenario uninterrupted, then the same command killed with SIGKILL (the
  command and its workers: ``kill -9`` of its process group) at ``--kills`` random moments, restarted
  after each, and run to the end; the two summaries must be byte-identical and the episode rows the
  same, none lost or repeated.
- ray: the quickstart scenario on the Ray backend (a local instance) against the local pool's summary.
- table-4-6: ``navtactic run scenarios/thesis-sweeps.toml --only table-4-6`` (64 hidden-layer
  combinations of dqn-thesis, one epoch each), timed, with its heat map.

Each check writes its figures into the JSON as it ends, so checks can be run one at a time; every figure
in the report comes from that JSON.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from navtactic.artifacts import atomic_write_json, atomic_write_text

QUICKSTART = "scenarios/quickstart.toml"
SWEEPS = "scenarios/thesis-sweeps.toml"
CHECKS = ("resume", "ray", "table-4-6")


def navtactic(*args) -> list[str]:
    return [sys.executable, "-m", "navtactic", *map(str, args)]


def run(command: list[str]) -> float:
    """Run ``command`` to its end; its wall time [s]. A failure stops the benchmark."""
    start = time.perf_counter()
    proc = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed: {proc.stderr.strip().splitlines()[-1:]}")
    return time.perf_counter() - start


def episode_rows(out: Path) -> list[tuple]:
    with (out / "episodes.csv").open(encoding="utf-8", newline="") as f:
        return [tuple(r.items()) for r in csv.DictReader(f)]


def check_resume(work: Path, kills: int, workers: int, seed: int) -> dict:
    ref, cut = work / "resume-reference", work / "resume-killed"
    for d in (ref, cut):
        shutil.rmtree(d, ignore_errors=True)
    seconds = run(navtactic("run", QUICKSTART, "--out", ref, "--workers", workers))
    print(f"  reference run: {seconds:.0f} s", flush=True)
    rng = np.random.default_rng(seed)
    landed, moments, attempts = 0, [], 0
    while landed < kills and attempts < 5 * kills:
        attempts += 1
        moment = float(rng.uniform(0.5, max(1.0, seconds / (kills + 1))))  # so that all of them land mid-batch
        proc = subprocess.Popen(
            navtactic("run", QUICKSTART, "--out", cut, "--workers", workers),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            proc.wait(timeout=moment)
            print(f"  run {attempts} ended before its kill at {moment:.1f} s", flush=True)
            break  # nothing was left to do: the batch is complete
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            landed += 1
            moments.append(round(moment, 2))
            done = len(list((cut / "cells").glob("*.json"))) if (cut / "cells").is_dir() else 0
            print(f"  kill -9 {landed} at {moment:.1f} s: {done} cell files stored", flush=True)
    run(navtactic("run", QUICKSTART, "--out", cut, "--workers", workers))
    a, b = episode_rows(ref), episode_rows(cut)
    return {
        "reference_seconds": round(seconds, 1),
        "kills": landed,
        "kill_moments_s": moments,
        "summary_identical": (ref / "summary.csv").read_bytes() == (cut / "summary.csv").read_bytes(),
        "episode_rows": len(b),
        "reference_episode_rows": len(a),
        "repeated_rows": len(b) - len(set(b)),
        "lost_rows": len(set(a) - set(b)),
        "rows_identical": a == b,
    }


def check_ray(work: Path, workers: int) -> dict:
    local, ray = work / "ray-local", work / "ray-ray"
    for d in (local, ray):
        shutil.rmtree(d, ignore_errors=True)
    local_s = run(navtactic("run", QUICKSTART, "--out", local, "--workers", workers))
    ray_s = run(navtactic("run", QUICKSTART, "--out", ray, "--workers", workers, "--backend", "ray"))
    return {
        "local_seconds": round(local_s, 1),
        "ray_seconds": round(ray_s, 1),
        "summary_identical": (local / "summary.csv").read_bytes() == (ray / "summary.csv").read_bytes(),
        "rows_identical": episode_rows(local) == episode_rows(ray),
    }


def check_table(work: Path, workers: int, results: Path) -> dict:
    out = work / "table-4-6"
    shutil.rmtree(out, ignore_errors=True)
    seconds = run(navtactic("run", SWEEPS, "--only", "table-4-6", "--out", out, "--workers", workers))
    cells = [json.loads(p.read_text(encoding="utf-8")) for p in (out / "cells").glob("*.json")]
    longest = max(c["seconds"]["train"] + c["seconds"]["eval"] for c in cells)
    kept = results / "batch-runner"
    kept.mkdir(parents=True, exist_ok=True)
    for png in out.glob("*heat*.png"):
        shutil.copy(png, kept / png.name)
    shutil.copy(out / "summary.md", kept / "table-4-6-summary.md")
    return {
        "seconds": round(seconds, 1),
        "cells": len(cells),
        "longest_cell_seconds": round(longest, 1),
        **table_figures(out),
        "heat_maps": sorted(p.name for p in kept.glob("*heat*.png")),
    }


def table_figures(out: Path) -> dict:
    """The sweep's result values against the thesis's Table 4.6 (each cell's anchor in summary.csv)."""
    with (out / "summary.csv").open(encoding="utf-8", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["metric"] == "result_value"]
    ours = np.array([float(r["mean"]) for r in rows])
    thesis = np.array([float(r["anchor_mean"]) for r in rows])
    return {
        "result_value_min": float(ours.min()),
        "result_value_max": float(ours.max()),
        "mean_abs_difference_to_thesis": round(float(np.abs(ours - thesis).mean()), 6),
        "correlation_with_thesis": round(float(np.corrcoef(ours, thesis)[0, 1]), 4),
    }


def report(d: dict) -> str:
    lines = [
        "# The batch runner's goals",
        "",
        f"Measured on {d['cpus']} CPUs by the command each section names; every figure below comes from "
        "`results/batch-runner.json`, which those commands wrote.",
        "",
    ]
    r = d.get("resume")
    if r:
        ok = r["kills"] >= 10 and r["summary_identical"] and r["rows_identical"]
        lines += [
            "## Resume after kill -9",
            "",
            f"`{r['command']}`",
            "",
            f"- {'met' if ok else 'not met'}: ten `kill -9` interruptions at random moments of a batch, then a "
            f"rerun: identical summary, no duplicated or lost episode row (goal).",
            f"- measured: {r['kills']} kills (of the command and its workers) at "
            f"{', '.join(f'{m:g}' for m in r['kill_moments_s'])} s after each start; summary.csv "
            f"{'byte-identical' if r['summary_identical'] else 'different'} to the uninterrupted run's "
            f"({r['reference_seconds']:g} s); {r['episode_rows']} episode rows against "
            f"{r['reference_episode_rows']}, {r['repeated_rows']} repeated, {r['lost_rows']} lost.",
            "",
        ]
    r = d.get("ray")
    if r:
        ok = r["summary_identical"] and r["rows_identical"]
        lines += [
            "## Ray against the local pool",
            "",
            f"`{r['command']}`",
            "",
            f"- {'met' if ok else 'not met'}: local and Ray backends give identical summaries on the "
            f"quickstart scenario (goal).",
            f"- measured: summary.csv {'identical' if r['summary_identical'] else 'different'}, episode rows "
            f"{'identical' if r['rows_identical'] else 'different'}; {r['local_seconds']:g} s on the local "
            f"pool, {r['ray_seconds']:g} s on Ray (a local instance, started by the command).",
            "",
        ]
    r = d.get("table-4-6")
    if r:
        ok = r["seconds"] <= 1800
        lines += [
            "## The thesis's Table 4.6 sweep",
            "",
            f"`{r['command']}`",
            "",
            f"- {'met' if ok else 'not met'}: Table 4.6's 64 hidden-layer combinations, one epoch of "
            f"`dqn-thesis` each, in ≤ 30 minutes on this machine, with its heat map (goal).",
            f"- measured: {r['cells']} cells in {r['seconds'] / 60:.1f} min, the longest "
            f"{r['longest_cell_seconds']:g} s (the thesis's largest single cell: 1,999 s). Result values "
            f"from {100 * r['result_value_min']:.2f}% to {100 * r['result_value_max']:.2f}% (the thesis's "
            f"table beside ours: `batch-runner/table-4-6-summary.md`)"
            + (
                "."
                if "correlation_with_thesis" not in r
                else f"; against the thesis's 64 values: {100 * r['mean_abs_difference_to_thesis']:.2f} points apart "
                f"on average, correlation {r['correlation_with_thesis']:.2f}."
            ),
            *[f"- heat map: `batch-runner/{name}`" for name in r["heat_maps"]],
            "",
        ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="append", choices=CHECKS, help="Run only these checks (default: all).")
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0, help="Seed of the kill moments.")
    parser.add_argument("--work", default="runs/batch-runner")
    parser.add_argument("--out", default="results")
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    out, work = Path(args.out), Path(args.work)
    path = out / "batch-runner.json"
    data = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    if not args.report_only:
        work.mkdir(parents=True, exist_ok=True)
        data["cpus"] = os.cpu_count()
        command = " ".join(["python", "benchmarks/batch_runner.py", *sys.argv[1:]])
        for check in args.check or CHECKS:
            print(f"{check} ...", flush=True)
            if check == "resume":
                data[check] = check_resume(work, args.kills, args.workers, args.seed)
            elif check == "ray":
                data[check] = check_ray(work, args.workers)
            else:
                data[check] = check_table(work, args.workers, out)
            data[check]["command"] = command
            atomic_write_json(path, data)
    atomic_write_text(out / "batch-runner.md", report(data))
    print(f"wrote {out / 'batch-runner.md'}")


if __name__ == "__main__":
    main()
