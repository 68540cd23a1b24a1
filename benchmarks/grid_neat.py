"""Benchmark of NEAT evolution on the grid task against the thesis; writes results/grid-<algo>-<M>min.json and .md.

Each seed is one `navtactic grid train --algo neat` run (our best setup, its defaults; or `--algo hyperneat`)
of a fixed wall-time budget of M minutes on one core. Run from the project root:

    python benchmarks/grid_neat.py                     # seeds 0-2, 30 minutes each, one after the other
    python benchmarks/grid_neat.py --minutes 6         # the 6-minute check
    python benchmarks/grid_neat.py --only-seed 1       # one seed (to run seeds side by side, one core each)
    python benchmarks/grid_neat.py --algo hyperneat    # HyperNEAT on the same budget (results/grid-hyperneat-30min)
    python benchmarks/grid_neat.py --report-only       # rebuild the .md from the JSON

Resumable: a finished run with the same budget is read back from its folder; an interrupted one
resumes from its checkpoint for the minutes it has left. The report is rebuilt from every finished
seed folder under --runs each time; every figure in it comes from the JSON, except the thesis's,
which are named as such.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

from navtactic.artifacts import atomic_write_json, atomic_write_text
from navtactic.batch.runner import machine
from navtactic.grid.job import GridTrainJob, first_reached, train_grid_policy
from navtactic.grid.metrics import format_rate
from navtactic.grid.neat import CHECKPOINT, read_checkpoint
from navtactic.grid.thesis import NEAT_FINAL
from navtactic.stats import format_mean_std

OPTIONS = {"generations": 1_000_000, "checkpoint_every": 25}
"""Beyond the learner's defaults: no generation limit (the budget is wall time), a checkpoint every 25."""
MARKS = (100, 250, 500, 1000, 2000)
"""Generations at which the test result of the generation's best genome is reported."""
GOAL = 0.93
"""A second level whose first passing is reported (issue: the time at which each run passed 93%)."""
TARGET = 0.95
"""The goal's level (≥ 95% of the test grids in 30 minutes); its first passing is reported too."""


def command(algo: str, seed: int, out: Path, minutes: float, workers: int) -> str:
    return (f"navtactic grid train --algo {algo} --seed {seed} --out {out} --minutes {minutes:g} "
            f"--generations {OPTIONS['generations']} --checkpoint-every {OPTIONS['checkpoint_every']} "
            f"--workers {workers} --json")


def levels_reached(curve: list[dict]) -> dict:
    """When the curve first passed the thesis's figure, 93% and 95% (generation and training seconds)."""
    def when(level: float) -> dict | None:
        reached = first_reached(curve, level)
        return None if reached is None else {"generation": reached["grids_seen"], "seconds": reached["seconds"]}

    return {"thesis_result_first_reached": when(NEAT_FINAL["test"]), "goal_first_reached": when(GOAL),
            "target_first_reached": when(TARGET)}


def run(algo: str, seed: int, root: Path, minutes: float, workers: int) -> None:
    out = root / f"{algo}-seed{seed}"
    sidecar = out / "policy.json"
    ckpt = out / CHECKPOINT
    if sidecar.is_file() and json.loads(sidecar.read_text()).get("info", {}).get("budget_minutes") == minutes:
        print(f"seed {seed}: reusing {out}", flush=True)
        data = json.loads(sidecar.read_text())  # the levels are read from its curve again (a level may be new)
        data["info"] = {**data["info"], **levels_reached(read_checkpoint(ckpt)["curve"])}
        atomic_write_json(sidecar, data)
        return
    resume = ckpt.is_file()
    left = minutes - read_checkpoint(ckpt)["seconds"] / 60.0 if resume else minutes
    print(f"seed {seed}: {'resuming' if resume else 'training'} for {left:.1f} minutes ...", flush=True)
    options = {**OPTIONS, "minutes": minutes, "workers": workers}  # the whole budget: a resumed run counts
    # the minutes it had trained before
    s = train_grid_policy(GridTrainJob(algo=algo, seed=seed, out=out, options=options, progress=False,
                                       resume=resume))
    curve = read_checkpoint(ckpt)["curve"]
    info = {
        "budget_minutes": minutes,
        "generations": s["generations"],
        **levels_reached(curve),
        "best_nodes": s["best_nodes"],
        "best_links": s["best_links"],
        "marks": {str(m): curve[m - 1]["solved_rate"] for m in MARKS if m <= len(curve)},
        "command": command(algo, seed, out, minutes, workers),
        "loadavg_1min_end": round(os.getloadavg()[0], 2),
    }
    data = json.loads(sidecar.read_text())
    data["info"] = {**data.get("info", {}), **info}
    atomic_write_json(sidecar, data)
    print(f"  {s['generations']} generations, test {format_rate(s['metrics']['test']['solved_rate'])}", flush=True)


SETUPS = {"neat": "our best setup: `fast.cfg`, the egocentric encoding, 1,500 training grids a generation",
          "hyperneat": "a CPPN evolved with `hyperneat.cfg` painting the egocentric substrate's weights, 1,500 "
                       "training grids a generation"}


def _when(first: dict | None | str) -> str:
    if first == "not recorded":  # runs made before the benchmark recorded this level
        return "—"
    return "not reached" if not first else f"{first['seconds'] / 60:.1f} min (generation {first['generation']})"


def report(d: dict) -> str:
    rows, env, minutes, algo = d["runs"], d["environment"], d["minutes"], d.get("algo", "neat")
    level = format_rate(d["thesis"]["test"])
    lines = [f"# `{algo}` evolution on the grid task: {minutes:g}-minute runs", "",
             f"Reproduce with `python benchmarks/grid_neat.py --algo {algo} --minutes {minutes:g}` (every seed, one "
             f"after the other) or with `--only-seed S` per seed (the last invocation was `{d['command']}`); every "
             "figure below is computed from the JSON beside this file, which that command wrote, except those named "
             f"as the thesis's. Each run is `--algo {algo}` ({SETUPS[algo]}) with the workers its command "
             "gives (one: one core).",
             f"Machine: {env.get('cpu', 'processor not recorded')}, {env['cpus']} CPUs, Python {env['python']}.", "",
             f"| seed | generations | minutes | s / generation | test result value | time to reach {level} (thesis) | "
             f"time to reach {format_rate(GOAL)} | time to reach {format_rate(TARGET)} | all 43,472 grids | "
             "optimal steps (all) | best genome nodes / links | load avg at end |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        lines.append(f"| {r['seed']} | {r['generations']} | {r['train_seconds'] / 60:.1f} | "
                     f"{r['train_seconds'] / r['generations']:.2f} | "
                     f"{format_rate(m['test']['solved_rate'])} | {_when(r.get('thesis_result_first_reached'))} | "
                     f"{_when(r.get('goal_first_reached', 'not recorded'))} | "
                     f"{_when(r.get('target_first_reached', 'not recorded'))} | "
                     f"{format_rate(m['all']['solved_rate'])} | "
                     f"{format_rate(m['all']['optimal_rate'])} | {r['best_nodes']} / {r['best_links']} | "
                     f"{r['loadavg_1min_end']} |")
    if rows:
        test = [r["metrics"]["test"]["solved_rate"] for r in rows]
        lines += ["", f"Mean over {len(rows)} seeds: test {format_mean_std(test)} (thesis: {level} after "
                  f"{d['thesis']['generations']:,} generations, {d['thesis']['time']}).", "", "Commands:", ""]
        lines += [f"    {r['command']}" for r in rows]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", choices=sorted(SETUPS), default="neat")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--only-seed", type=int, default=None)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--runs", type=Path, default=None, help="default: runs/bench-grid-neat-<M>min")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    md, js = (args.results / f"grid-{args.algo}-{args.minutes:g}min.{ext}" for ext in ("md", "json"))
    if args.report_only:
        atomic_write_text(md, report(json.loads(js.read_text())))
        print(f"wrote {md}")
        return
    runs = args.runs or Path(f"runs/bench-grid-{args.algo}-{args.minutes:g}min")
    for seed in [args.only_seed] if args.only_seed is not None else range(args.seeds):
        run(args.algo, seed, runs, args.minutes, args.workers)
    rows = []
    for folder in sorted(runs.glob(f"{args.algo}-seed*")):
        sidecar = folder / "policy.json"
        if sidecar.is_file():
            data = json.loads(sidecar.read_text())
            if data.get("info", {}).get("budget_minutes") == args.minutes:
                rows.append({"seed": data["seed"], "metrics": data["metrics"],
                             "train_seconds": data["train_seconds"], **data["info"]})
    rows.sort(key=lambda r: r["seed"])
    env = {**machine(), "python": platform.python_version()}
    data = {"algo": args.algo, "minutes": args.minutes, "options": OPTIONS, "runs": rows, "thesis": NEAT_FINAL,
            "environment": env,
            "command": " ".join(["python", "benchmarks/grid_neat.py", *sys.argv[1:]])}
    atomic_write_json(js, data)
    atomic_write_text(md, report(data))
    print(f"wrote {md}")


if __name__ == "__main__":
    main()
