"""Every highway learner's training speed on the batched simulator, side by side; writes results/training-speed.md
and .json.

Run from the project root:

    python benchmarks/training_speed.py                  # 60 s of training per learner
    python benchmarks/training_speed.py --seconds 120
    python benchmarks/training_speed.py --only ppo-batched   # one learner (the report then holds only it)
    python benchmarks/training_speed.py --report-only    # rebuild the .md from the JSON

Each learner trains on highway-fast on the batched simulator (``--sim batched``) with its default options for
a wall-clock budget (``minutes``), seed 0, in this process on all of the machine's cores that torch takes;
the figure is environment steps (transitions the learner consumed) per second of its training, start-up and
saving included. NEAT counts the steps its genomes drove. Every figure in the report comes from the JSON this
command wrote.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from navtactic import registry
from navtactic.artifacts import measured_report, run_environment

LEARNERS = ("sac", "td3", "ppo", "dqn", "neat", "ppo-batched", "dqn-batched")
GOAL = 20_000
"""Steps a second of training the batched learners must reach on this two-core machine (issues 31 and 41)."""
GOALS = {"ppo-batched": "issue 31", "dqn-batched": "issue 41"}
"""The learners a goal is set for, and where it was set."""


def measure(args) -> dict:
    from navtactic.highway.job import HighwayTrainJob

    command = " ".join(["python", "benchmarks/training_speed.py", *sys.argv[1:]])
    rows = []
    for name in args.only or LEARNERS:
        print(f"{name}: {args.seconds:g} s of training ...", flush=True)
        with tempfile.TemporaryDirectory() as folder:
            job = HighwayTrainJob(
                algo=name,
                env="highway-fast",
                seed=0,
                out=Path(folder) / name,
                steps=10**12 if name != "neat" else 10**6,
                minutes=args.seconds / 60,
                simulator="batched",
                progress=False,
                threads=os.cpu_count() or 1,
            )
            learner = registry.level("highway").trainer(name)
            assert learner.train is not None
            _, summary = learner.train(job)
        steps = summary.get("train_env_steps", summary["train_steps"])
        rows.append(
            {
                "learner": name,
                "steps": int(steps),
                "seconds": float(summary["train_seconds"]),
                "steps_per_s": steps / float(summary["train_seconds"]),
            }
        )
        print(f"  {rows[-1]['steps']:,} steps in {rows[-1]['seconds']:.0f} s: {rows[-1]['steps_per_s']:,.0f}/s")
    return {
        "command": command,
        "rows": rows,
        "environment": run_environment(),
    }


def report(d: dict) -> str:
    env = d["environment"]
    lines = [
        "# Training speed of the highway learners on the batched simulator",
        "",
        f"Measured by `{d['command']}`; every figure below is computed from `results/training-speed.json`, "
        f"which it wrote. Machine: {env['cpus']} CPUs, Python {env['python']}, load average "
        f"{env['loadavg_1min_end']} at the end.",
        "",
        "highway-fast on the batched simulator, each learner with its default options and seed 0, for a "
        "wall-clock budget; environment steps the learner consumed per second of training.",
        "",
        "| learner | steps | seconds | steps/s | steps in 30 minutes at this rate | goal |",
        "|---|---|---|---|---|---|",
    ]
    for r in d["rows"]:
        goal = f"≥ {GOAL:,}/s ({GOALS[r['learner']]})" if r["learner"] in GOALS else "—"
        lines.append(
            f"| {r['learner']} | {r['steps']:,} | {r['seconds']:.0f} | {r['steps_per_s']:,.0f} | "
            f"{r['steps_per_s'] * 1800 / 1e6:,.1f} M | {goal} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--only", action="append", choices=LEARNERS)
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    stem = "training-speed"
    path = measured_report(Path("results"), stem, lambda: measure(args), report, args.report_only)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
