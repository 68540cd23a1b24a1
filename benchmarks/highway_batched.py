"""The batched highway simulator against stock highway-env: speed and fidelity; writes results/highway-batched.md
and .json.

Run from the project root:

    python benchmarks/highway_batched.py                 # the full check (about half an hour, one core)
    python benchmarks/highway_batched.py --quick         # a few episodes, to try it
    python benchmarks/highway_batched.py --report-only   # rebuild the .md from the JSON

Speed: random continuous actions, one process, resets included: stock highway-env's own code
(``fast_path = false``) one environment at a time against the batched simulator stepping ``--batch``
environments at once (``navtactic bench highway`` measures the same). Fidelity: whole episodes,
each started from its seed by both (the simulator draws its own initial state), with the same actions
(navtactic's IDM+MOBIL driver's on the stock road, and uniform random ones); every step every
vehicle's position is compared, and the events (crashes, every vehicle's lane and target lane, reward,
termination, truncation). Every figure in the report comes from the JSON this command wrote.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from navtactic.artifacts import measured_report, run_environment
from navtactic.highway.bench import batched_steps_per_second, compare_batched, steps_per_second
from navtactic.highway.scenarios import make_env

GOAL_SPEEDUP = 500.0
GOAL_POSITION_M = 1e-6
CHECKS = {
    "full": [
        ("highway-fast", "idm", 120, 150, 0),
        ("highway-fast", "random", 50, 150, 1000),
        ("highway", "idm", 20, 200, 0),
        ("highway", "random", 10, 200, 1000),
    ],
    "quick": [
        ("highway-fast", "idm", 3, 150, 0),
        ("highway-fast", "random", 3, 150, 1000),
        ("highway", "idm", 1, 50, 0),
        ("highway", "random", 1, 50, 1000),
    ],
}
"""(scenario, actions, episodes, steps at most, first seed) of each fidelity check."""


def measure(args) -> dict:
    command = " ".join(["python", "benchmarks/highway_batched.py", *sys.argv[1:]])
    size = "quick" if args.quick else "full"
    speed = []
    for name in ("highway-fast", "highway"):
        print(f"{name}: speed ...", flush=True)
        stock = steps_per_second(lambda name=name: make_env(name, {"fast_path": False}), args.seconds)
        fast = batched_steps_per_second(name, args.batch, args.seconds)
        speed.append(
            {
                "scenario": name,
                "stock_steps_per_s": stock,
                "fast_steps_per_s": fast,
                "batch": args.batch,
                "speedup": fast / stock,
            }
        )
        print(f"  stock {stock:,.1f}, batched {fast:,.0f} steps/s: x{fast / stock:,.0f}", flush=True)
    fidelity = []
    for name, actions, episodes, steps, first in CHECKS[size]:
        print(f"{name}: {episodes} episodes of {actions} actions ...", flush=True)
        fidelity.append(compare_batched(name, episodes, steps, actions, first_seed=first))
        print(f"  max position difference {fidelity[-1]['max_position_diff_m']:g} m", flush=True)
    return {
        "command": command,
        "size": size,
        "speed": speed,
        "fidelity": fidelity,
        "environment": run_environment(),
    }


def report(d: dict) -> str:
    env = d["environment"]
    lines = [
        "# The batched highway simulator against stock highway-env",
        "",
        f"Measured by `{d['command']}`; every figure below is computed from `results/highway-batched.json`, "
        f"which it wrote. Machine: {env['cpus']} CPUs, Python {env['python']}, load average "
        f"{env['loadavg_1min_end']} at the end.",
        "",
        "`navtactic/highway/sim/` keeps every vehicle of B highways in arrays and steps them in numba, "
        "following highway-env 1.12's `IDMVehicle`, `ControlledVehicle`, `Vehicle`, `Road` and "
        "`KinematicObservation` operation for operation; it draws initial states with the same calls on the "
        "same random generator as highway-env, so a seed starts the same road in both.",
        "",
        "## Speed",
        "",
        "Random continuous actions, one process on one core, resets included.",
        "",
        "| scenario | highway-env's code steps/s | batched steps/s | environments at once | speed-up | goal |",
        "|---|---|---|---|---|---|",
    ]
    for r in d["speed"]:
        goal = f"≥ {GOAL_SPEEDUP:g}x" if r["scenario"] == "highway-fast" else "—"
        lines.append(
            f"| {r['scenario']} | {r['stock_steps_per_s']:,.1f} | {r['fast_steps_per_s']:,.0f} | "
            f"{r['batch']} | {r['speedup']:,.0f}x | {goal} |"
        )
    lines += [
        "",
        "## Fidelity",
        "",
        "Whole episodes (to their end or the step limit), both started from the episode's seed and given the "
        "same actions; every step, every vehicle's position and the events (crashes, lanes, target lanes, "
        "reward within 1e-9, termination, truncation) are compared.",
        "",
        "| scenario | actions | episodes | steps compared | max position difference m | max observation "
        "difference | events |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in d["fidelity"]:
        events = (
            "the same"
            if r["first_event_difference_at_step"] is None
            else f"differ from step {r['first_event_difference_at_step']}"
        )
        lines.append(
            f"| {r['scenario']} | {r['actions']} | {r['episodes']} | {r['steps']:,} | "
            f"{r['max_position_diff_m']:.3g} | {r['max_observation_diff']:.3g} | {events} |"
        )
    episodes = sum(r["episodes"] for r in d["fidelity"])
    worst = max(r["max_position_diff_m"] for r in d["fidelity"])
    same = all(r["first_event_difference_at_step"] is None for r in d["fidelity"])
    fast = next(r for r in d["speed"] if r["scenario"] == "highway-fast")
    lines += [
        "",
        "## Goals (issue 10)",
        "",
        f"- speed-up on highway-fast ≥ {GOAL_SPEEDUP:g}x: measured {fast['speedup']:,.0f}x "
        f"({'met' if fast['speedup'] >= GOAL_SPEEDUP else 'not met'});",
        f"- positions within {GOAL_POSITION_M:g} m with the same events on at least 200 episodes: "
        f"{episodes} episodes, largest difference {worst:.3g} m, events "
        f"{'the same' if same else 'different'} "
        f"({'met' if episodes >= 200 and worst <= GOAL_POSITION_M and same else 'not met'}).",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0, help="time to measure each speed")
    ap.add_argument("--batch", type=int, default=256, help="environments the simulator steps at once")
    ap.add_argument("--quick", action="store_true", help="a few episodes of each fidelity check")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    print(f"wrote {measured_report(args.results, 'highway-batched', lambda: measure(args), report, args.report_only)}")


if __name__ == "__main__":
    main()
