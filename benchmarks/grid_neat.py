"""Benchmark of NEAT evolution on the grid task against the thesis; writes results/grid-neat-evolution.json
and .md.

Each seed is one `navtactic grid train --algo neat` run of a fixed wall-time budget (30 minutes by
default, the goal of issue 3) with the options below. Run from the project root:

    python benchmarks/grid_neat.py                   # seeds 0-2, 30 minutes each, one after the other
    python benchmarks/grid_neat.py --seeds 1 --minutes 5
    python benchmarks/grid_neat.py --only-seed 1     # one seed (to run seeds side by side, one core each)

Resumable: a finished run with the same options is read back from its folder; an interrupted one
resumes from its checkpoint for the minutes it has left. The report is rebuilt from every finished
seed folder under --runs each time.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

import numpy as np

from navtactic.artifacts import atomic_write_json, atomic_write_text
from navtactic.learn.gridjob import GridTrainJob, train_grid_policy
from navtactic.learn.neat.train import CHECKPOINT, read_checkpoint

THESIS = {"test": 0.6996, "generations": 10000, "time": "9 d 22 h"}
OPTIONS = {
    "encoding": "ego",
    "neat_config": "navtactic/learn/neat/fast.cfg",
    "train_sample": 1500,
    "generations": 1_000_000,
    "checkpoint_every": 25,
}
"""The configuration measured: `fast.cfg` (thesis.cfg with MultiNEAT's one mutation kind per baby,
gentler weight mutation, node_add_prob 0.03), the egocentric encoding, a fresh 1,500 of the 7,500
training grids per generation."""


def command(seed: int, out: Path, minutes: float, workers: int) -> str:
    return (f"navtactic grid train --algo neat --seed {seed} --out {out} --minutes {minutes:g} "
            f"--generations {OPTIONS['generations']} --checkpoint-every {OPTIONS['checkpoint_every']} "
            f"--encoding {OPTIONS['encoding']} --neat-config {OPTIONS['neat_config']} "
            f"--set train_sample={OPTIONS['train_sample']} --workers {workers} --json")


def run(seed: int, root: Path, minutes: float, workers: int) -> dict:
    out = root / f"neat-seed{seed}"
    sidecar = out / "policy.json"
    ckpt = out / CHECKPOINT
    if sidecar.is_file():
        data = json.loads(sidecar.read_text())
        info = data.get("info", {})
        if info.get("budget_minutes") == minutes:
            print(f"seed {seed}: reusing {out}", flush=True)
            return {"seed": seed, "metrics": data["metrics"], **info}
    resume = ckpt.is_file()
    left = minutes
    if resume:
        left = minutes - read_checkpoint(ckpt)["seconds"] / 60.0
    print(f"seed {seed}: {'resuming' if resume else 'training'} for {left:.1f} minutes ...", flush=True)
    options = {**OPTIONS, "minutes": max(left, 0.01), "workers": workers}
    s = train_grid_policy(GridTrainJob(algo="neat", seed=seed, out=out, options=options, progress=False,
                                       resume=resume))
    curve = json.loads((out / CHECKPOINT).read_text())["curve"]
    first = s.get("thesis_result_first_passed")
    info = {
        "budget_minutes": minutes,
        "train_seconds": s["train_seconds"],
        "generations": s["generations"],
        "thesis_result_first_passed": first,
        "best_nodes": s.get("best_nodes"),
        "best_links": s.get("best_links"),
        "marks": {str(m): curve[m - 1]["solved_rate"] for m in (100, 250, 500, 1000, 2000) if m <= len(curve)},
        "command": command(seed, out, minutes, workers),
        "loadavg_1min_end": round(os.getloadavg()[0], 2),
    }
    data = json.loads(sidecar.read_text())
    data["info"] = {**data.get("info", {}), **info}
    atomic_write_json(sidecar, data)
    print(f"  {s['generations']} generations, test {100 * s['metrics']['test']['solved_rate']:.2f}%", flush=True)
    return {"seed": seed, "metrics": s["metrics"], **info}


def pct(x: float) -> str:
    return f"{100 * x:.2f}%"


def report(rows: list[dict], env: dict) -> str:
    lines = ["# NEAT evolution on the grid task: 30-minute runs", "",
             "Measured by `python benchmarks/grid_neat.py` (numbers copied from `results/grid-neat-evolution.json`).",
             f"Machine: {env['cpus']} CPUs, Python {env['python']}.", "",
             "| seed | generations | minutes | test result value | time to pass 69.96% | all 43,472 grids | "
             "optimal steps (all) | best genome nodes / links | load avg at end |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m, first = r["metrics"], r.get("thesis_result_first_passed")
        when = "not passed" if not first else f"{first['seconds'] / 60:.1f} min (generation {first['generation']})"
        lines.append(f"| {r['seed']} | {r['generations']} | {r['train_seconds'] / 60:.1f} | "
                     f"{pct(m['test']['solved_rate'])} | {when} | {pct(m['all']['solved_rate'])} | "
                     f"{pct(m['all']['optimal_rate'])} | {r['best_nodes']} / {r['best_links']} | "
                     f"{r['loadavg_1min_end']} |")
    if rows:
        test = [r["metrics"]["test"]["solved_rate"] for r in rows]
        lines += ["", f"Mean over {len(rows)} seeds: test {100 * np.mean(test):.2f}% ± {100 * np.std(test):.2f} "
                  f"(thesis: {pct(THESIS['test'])} after {THESIS['generations']:,} generations, {THESIS['time']}).",
                  "", "Commands:", ""]
        lines += [f"    {r['command']}" for r in rows]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--only-seed", type=int, default=None)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--runs", type=Path, default=Path("runs/bench-grid-neat"))
    ap.add_argument("--results", type=Path, default=Path("results"))
    args = ap.parse_args()
    seeds = [args.only_seed] if args.only_seed is not None else list(range(args.seeds))
    for seed in seeds:
        run(seed, args.runs, args.minutes, args.workers)
    rows = []
    for folder in sorted(args.runs.glob("neat-seed*")):
        sidecar = folder / "policy.json"
        if sidecar.is_file():
            data = json.loads(sidecar.read_text())
            if data.get("info", {}).get("budget_minutes") == args.minutes:
                rows.append({"seed": data["seed"], "metrics": data["metrics"], **data["info"]})
    rows.sort(key=lambda r: r["seed"])
    env = {"cpus": os.cpu_count(), "python": platform.python_version(), "machine": platform.machine()}
    args.results.mkdir(parents=True, exist_ok=True)
    atomic_write_json(args.results / "grid-neat-evolution.json", {"options": OPTIONS, "runs": rows,
                                                                  "thesis": THESIS, "environment": env})
    atomic_write_text(args.results / "grid-neat-evolution.md", report(rows, env))
    print(f"wrote {args.results / 'grid-neat-evolution.md'}")


if __name__ == "__main__":
    main()
