"""NEAT and HyperNEAT on the grid task against the thesis; writes results/grid-neat-<experiment>.md and .json.

The runs are the experiments of ``scenarios/grid-neat.toml``, each seed one cell of the batch runner (a
wall-time budget on one core, or a number of generations): trained or reused through the runner's cache,
resumed from its checkpoint after an interruption. This script adds what the batch summary does not give:
generations, seconds per generation, when each run first passed the thesis's 69.96%, 93% and 95%, the test
result at fixed generations, and the size of the best genome. Run from the project root:

    python benchmarks/grid_neat.py                               # 30min: 3 seeds x 30 minutes, one after the other
    python benchmarks/grid_neat.py --only 30min --workers 2      # two seeds side by side, one core each
    python benchmarks/grid_neat.py --only equal-time --workers 2 # NEAT against HyperNEAT, two encodings, 6 minutes
    python benchmarks/grid_neat.py --only hyperneat-cppn --workers 2  # what the CPPN paints, 600 generations
    python benchmarks/grid_neat.py --only 30min --report-only    # rebuild the .md from the JSON

Every figure in a report comes from the JSON beside it, which this command wrote from the runner's
policy folders, except the thesis's, which are named as such.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

from navtactic.artifacts import atomic_write_json, atomic_write_text
from navtactic.batch.runner import run_batch
from navtactic.batch.store import machine, read_batch
from navtactic.errors import NavtacticError
from navtactic.grid.job import first_reached, read_curve_csv
from navtactic.grid.metrics import format_rate
from navtactic.grid.thesis import NEAT_FINAL
from navtactic.stats import format_mean_std

SCENARIO = Path("scenarios/grid-neat.toml")
MARKS = (100, 250, 500, 1000, 2000)
"""Generations at which the test result of the generation's best genome is reported."""
GOAL = 0.93
"""A second level whose first passing is reported (issue: the time at which each run passed 93%)."""
TARGET = 0.95
"""The goal's level (≥ 95% of the test grids in 30 minutes); its first passing is reported too."""


def levels_reached(curve: list[dict]) -> dict:
    """When the curve first passed the thesis's figure, 93% and 95% (generation and training seconds)."""

    def when(level: float) -> dict | None:
        reached = first_reached(curve, level)
        return None if reached is None else {"generation": int(reached["grids_seen"]), "seconds": reached["seconds"]}

    return {
        "thesis_result_first_reached": when(NEAT_FINAL["test"]),
        "goal_first_reached": when(GOAL),
        "target_first_reached": when(TARGET),
    }


def run_row(folder: Path, cell: dict) -> dict:
    """One seed's figures, read from its policy folder (sidecar and curve)."""
    data = json.loads((folder / "policy.json").read_text(encoding="utf-8"))
    curve = read_curve_csv(folder / "curve.csv")
    info = data.get("info", {})
    return {
        "policy": cell["policy"],
        "algo": cell["algo"],
        "seed": cell["seed"],
        "metrics": data["metrics"],
        "train_seconds": data["train_seconds"],
        "generations": info["generations"],
        "best_nodes": info["best_nodes"],
        "best_links": info["best_links"],
        "budget_minutes": cell["train"]["options"].get("minutes"),
        **levels_reached(curve),
        "marks": {str(m): curve[m - 1]["solved_rate"] for m in MARKS if m <= len(curve)},
        "encoding": cell["train"].get("resolved", {}).get("options", {}).get("encoding"),
        "policy_folder": folder.name,
    }


def measure(experiment: str, workers: int) -> dict:
    command = ["python", "benchmarks/grid_neat.py", *sys.argv[1:]]
    result = run_batch([SCENARIO], workers=workers, only=[experiment], command=command)
    out = Path(result["out"])
    cells = [c for c in read_batch(out)["cells"] if c["experiment"] == experiment and c["train"] is not None]
    rows = [run_row(out / "policies" / c["train_key"], c) for c in cells]
    return {
        "experiment": experiment,
        "runs": rows,
        "thesis": NEAT_FINAL,
        "batch": str(out),
        "environment": {**machine(), "python": platform.python_version()},
        "command": " ".join(command),
    }


def _when(first: dict | None | str) -> str:
    if first == "not recorded":  # runs made before the benchmark recorded this level
        return "—"
    return "not reached" if not first else f"{first['seconds'] / 60:.1f} min (generation {first['generation']})"


def report(d: dict) -> str:
    """The report of one experiment's JSON: a table of seeds per policy, then the means side by side."""
    env, level = d["environment"], format_rate(d["thesis"]["test"])
    experiment = d.get("experiment")
    rows = d["runs"]
    title = (
        f"experiment `{experiment}` of `scenarios/grid-neat.toml`" if experiment else f"{d['minutes']:g}-minute runs"
    )
    how = (
        f"`python benchmarks/grid_neat.py --only {experiment}` (add `--workers N` to run N seeds side by side, "
        "one core each)"
        if experiment
        else "the benchmark's earlier form, with the command below"
    )
    lines = [
        f"# NEAT on the grid task: {title}",
        "",
        f"Reproduce with {how}; the last invocation was `{d['command']}`. Every figure below is computed from "
        "the JSON beside this file, which that command wrote, except those named as the thesis's. "
        + (
            "The budget is generations, so every figure but the times is the same on any machine."
            if rows and all(r.get("budget_minutes") is None for r in rows)
            else "The budget is wall time on one core a run, so the generations a run gets depend on the machine and "
            "its load."
        ),
        f"Machine: {env.get('cpu', 'processor not recorded')}, {env['cpus']} CPUs, Python {env['python']}.",
        "",
    ]
    policies = list(dict.fromkeys(r.get("policy", d.get("algo", "neat")) for r in rows))
    for policy in policies:
        mine = [r for r in rows if r.get("policy", d.get("algo", "neat")) == policy]
        first = mine[0]
        lines += [
            f"## {policy}",
            "",
            f"`--algo {first.get('algo', d.get('algo', 'neat'))}`, encoding "
            f"{first.get('encoding') or 'not recorded'}, "
            + (
                f"{first['budget_minutes']:g} minutes a run."
                if first.get("budget_minutes") is not None
                else f"{first['generations']:,} generations a run."
            ),
            "",
            f"| seed | generations | minutes | s / generation | test result value | time to reach {level} "
            f"(thesis) | time to reach {format_rate(GOAL)} | time to reach {format_rate(TARGET)} | "
            "all 43,472 grids | optimal steps (all) | best genome nodes / links |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in mine:
            m = r["metrics"]
            lines.append(
                f"| {r['seed']} | {r['generations']} | {r['train_seconds'] / 60:.1f} | "
                f"{r['train_seconds'] / r['generations']:.2f} | "
                f"{format_rate(m['test']['solved_rate'])} | {_when(r.get('thesis_result_first_reached'))} | "
                f"{_when(r.get('goal_first_reached', 'not recorded'))} | "
                f"{_when(r.get('target_first_reached', 'not recorded'))} | "
                f"{format_rate(m['all']['solved_rate'])} | "
                f"{format_rate(m['all']['optimal_rate'])} | {r['best_nodes']} / {r['best_links']} |"
            )
        marks = [m for m in map(str, MARKS) if all(m in r.get("marks", {}) for r in mine)]
        if marks:
            lines += [
                "",
                "Test result of each generation's best genome at fixed generations (mean ± std over seeds): "
                + ", ".join(f"generation {m}: {format_mean_std([r['marks'][m] for r in mine])}" for m in marks)
                + ".",
            ]
        lines.append("")
    lines += [
        "## Side by side",
        "",
        "| policy | seeds | test result value | all 43,472 grids | generations | thesis |",
        "|---|---|---|---|---|---|",
    ]
    for policy in policies:
        mine = [r for r in rows if r.get("policy", d.get("algo", "neat")) == policy]
        gens = [r["generations"] for r in mine]
        test = format_mean_std([r["metrics"]["test"]["solved_rate"] for r in mine])
        lines.append(
            f"| {policy} | {len(mine)} | {test} | "
            f"{format_mean_std([r['metrics']['all']['solved_rate'] for r in mine])} | "
            f"{min(gens):,}-{max(gens):,} | {level} after {d['thesis']['generations']:,} generations, "
            f"{d['thesis']['time']} |"
        )
    if not experiment:
        lines += ["", "Commands:", ""] + [f"    {r['command']}" for r in rows if "command" in r]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="30min", help="the experiment of scenarios/grid-neat.toml to run")
    ap.add_argument("--workers", type=int, default=1, help="cells side by side, one core each")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    md, js = (args.results / f"grid-neat-{args.only}.{ext}" for ext in ("md", "json"))
    try:
        data = json.loads(js.read_text(encoding="utf-8")) if args.report_only else measure(args.only, args.workers)
    except NavtacticError as exc:
        sys.exit(f"error: {exc}")
    if not args.report_only:
        atomic_write_json(js, data)
    atomic_write_text(md, report(data))
    print(f"wrote {md}")


if __name__ == "__main__":
    main()
