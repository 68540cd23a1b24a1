"""highway-env's own code against navtactic's fast path, step by step; writes results/highway-sim.md and .json.

Run from the project root:

    python benchmarks/highway_fast_path.py                    # 20 seeds x 2,000 steps a scenario
    python benchmarks/highway_fast_path.py --seeds 5 --steps 400
    python benchmarks/highway_fast_path.py --report-only      # rebuild the .md from the JSON
    python benchmarks/highway_fast_path.py --env highway-fast # re-measure one scenario, keep the others' rows

For each scenario both environments take the same random continuous actions; every step the
observations, rewards, terminations and every vehicle's position, speed, heading, lane and crash
flag are compared bit for bit (an episode's end starts the next seed). Steps per second are
measured on the same steps, one environment after the other, in one process. Every figure in the
report comes from the JSON this command wrote.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from navtactic.artifacts import measured_report, run_environment
from navtactic.highway.bench import compare_paths

SCENARIOS = ("highway-fast", "highway", "corridor", "merge")
GOALS = {"highway-fast": 3.0, "highway": 5.0}
"""The speed-ups issue 10 asks of step 1 (drop-in, bit-identical)."""


def measure(args) -> dict:
    """Compare the paths on ``--env`` (default: every scenario); scenarios not named keep their rows from
    the JSON already there, each row with the command, seeds and steps that measured it."""
    command = " ".join(["python", "benchmarks/highway_fast_path.py", *sys.argv[1:]])
    path = args.results / "highway-sim.json"
    kept = {}
    if args.env and path.is_file():
        kept = {r["scenario"]: r for r in rows_of(json.loads(path.read_text(encoding="utf-8")))}
    for name in args.env or SCENARIOS:
        print(f"{name}: {args.seeds} seeds x {args.steps} steps ...", flush=True)
        kept[name] = {
            "command": command,
            "seeds": args.seeds,
            "steps_per_seed": args.steps,
            **compare_paths(name, args.seeds, args.steps),
        }
        print(
            f"  x{kept[name]['fast_path_speedup']:.2f}, first difference: {kept[name]['first_difference_at_step']}",
            flush=True,
        )
    return {
        "scenarios": [kept[n] for n in SCENARIOS if n in kept],
        "environment": run_environment(),
    }


def rows_of(d: dict) -> list[dict]:
    """The JSON's rows, each with the command, seeds and steps that measured it (a JSON of one whole run
    keeps those once, at the top)."""
    return [
        {"command": d.get("command"), "seeds": d.get("seeds"), "steps_per_seed": d.get("steps_per_seed"), **r}
        for r in d["scenarios"]
    ]


def report(d: dict) -> str:
    env = d["environment"]
    d = {**d, "scenarios": rows_of(d)}
    commands = {
        r["command"]: [x["scenario"] for x in d["scenarios"] if x["command"] == r["command"]] for r in d["scenarios"]
    }
    lines = [
        "# The highway simulation: highway-env's code against the fast path",
        "",
        "Measured by "
        + "; ".join(f"`{c}` ({', '.join(names)})" for c, names in commands.items())
        + "; every figure below is computed from `results/highway-sim.json`, which those commands wrote. "
        f"Machine: {env['cpus']} CPUs, Python {env['python']}, load average {env['loadavg_1min_end']} at the "
        "end of the last.",
        "",
        "The fast path (`navtactic/highway/fast.py`, on by default; `fast_path = false` runs highway-env's own "
        "code) builds the Kinematics observation with numpy instead of pandas; preselects with numpy the "
        "vehicles that can be a neighbour (IDM, MOBIL) or a collision, and with float arithmetic the lanes "
        "that can be a vehicle's closest, then measures those with highway-env's own functions in its own "
        "order; and gives traffic's IDM `steering_control` and `acceleration` without `np.clip` on numbers. "
        "Both environments took the same random continuous actions for the seeds and steps of each row "
        "(the next seed after each episode's end); "
        "every step the observation, reward, termination and every vehicle's position, speed, heading, lane "
        "and crash flag were compared bit for bit. Steps per second are measured on those same steps, one "
        "environment after the other in one process, so both see the same load.",
        "",
        "| scenario | seeds x steps | steps compared | identical | max position difference m | "
        "highway-env code steps/s | fast path steps/s | speed-up | goal (issue 10, step 1) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in d["scenarios"]:
        same = "yes" if r["first_difference_at_step"] is None else f"no (from step {r['first_difference_at_step']})"
        goal = f"≥ {GOALS[r['scenario']]:g}x" if r["scenario"] in GOALS else "—"
        lines.append(
            f"| {r['scenario']} | {r['seeds']} x {r['steps_per_seed']:,} | {r['steps']:,} | {same} | "
            f"{r['max_position_diff_m']:g} | "
            f"{r['stock_path_steps_per_s']:,.0f} | {r['fast_path_steps_per_s']:,.0f} | "
            f"{r['fast_path_speedup']:.2f}x | {goal} |"
        )
    missed = [
        r["scenario"]
        for r in d["scenarios"]
        if r["scenario"] in GOALS and r["fast_path_speedup"] < GOALS[r["scenario"]]
    ]
    lines += [
        "",
        "Speed-up goals not met: " + ", ".join(missed) + "." if missed else "Every speed-up goal is met.",
        "",
        "Where the rest of a step goes (cProfile): highway-env's per-vehicle Python itself: the kinematic "
        "`step`, IDM's `acceleration` (`np.power`, `lane_distance_to`), MOBIL every second, `local_coordinates` "
        "of the few vehicles and lanes measured exactly, a few microseconds of interpreter overhead per call. "
        "Equal results leave no more to skip; the batched simulator (`navtactic/highway/sim/`, "
        "`results/highway-batched.md`) steps many roads at once in compiled arrays instead, within 1e-6 m "
        "of highway-env rather than bit for bit.",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", action="append", help="a scenario (repeatable; default: " + ", ".join(SCENARIOS) + ")")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--steps", type=int, default=2000, help="steps per seed")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    print(f"wrote {measured_report(args.results, 'highway-sim', lambda: measure(args), report, args.report_only)}")


if __name__ == "__main__":
    main()
