"""The tactical level's baselines and reward audit on every highway scenario; writes results/tactical.md and .json.

Run from the project root:

    python benchmarks/tactical_baselines.py                 # 20 episodes a baseline, 5 an audit policy
    python benchmarks/tactical_baselines.py --episodes 50
    python benchmarks/tactical_baselines.py --report-only   # rebuild the .md from the JSON
    python benchmarks/tactical_baselines.py --env corridor  # re-measure one scenario, keep the rest

For each scenario: IDM+MOBIL and the lane keeper on the same evaluation seeds, the reward audit's
policies (they farmed highway-env's own reward), IDM with three steering ranges (the choice of the
scenarios' range), and environment steps per second with random actions, for the scenario's config
and for stock highway-env's defaults; for the corridor also its example routes. Every figure in the
report comes from the JSON this command wrote.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from navtactic import registry
from navtactic.artifacts import measured_report, run_environment
from navtactic.highway.bench import throughput
from navtactic.highway.drivers import HACKS, ConstantSpeed, IDMDriver, driver
from navtactic.highway.evaluation import evaluate
from navtactic.highway.evaluation import format_interval as interval
from navtactic.highway.scenarios import COMMON, EXAMPLE_ROUTES, SCENARIOS, make_env

STEERING = (0.05, 0.1, 0.2)


BASELINES = registry.names("highway", "baseline")
"""The highway baselines of the registry (IDM+MOBIL, lane keeping); the audit policies are :data:`HACKS`."""


def policy_of(name: str):
    """A baseline of the registry, or an audit policy, by name."""
    return registry.learner("highway", name).make() if name in BASELINES else driver(name)


CONSTANT_SPEEDS = (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 1.0)
"""The audit's constant speeds that ignore traffic, as shares of the speed limit (the highways' 30 m/s, the
corridor's first lane); the first is the crawl at half the limit."""
CONSTANT_EPISODES = 200
"""Episodes of each constant speed, on the batched simulator (highway-env's dynamics)."""

ROUTES = {**EXAMPLE_ROUTES, "corridor-drop": {"net": "corridor-drop", "from": "ab", "to": "cd"}}
"""The corridor's example routes, and the small lane-drop network the tests use."""


def measure_scenario(name: str, args) -> dict:
    print(f"{name}: baselines ...", flush=True)
    rows = {}
    for policy in [*BASELINES, *HACKS]:
        episodes = args.episodes if policy in BASELINES else args.audit_episodes
        _, summary = evaluate(name, policy_of(policy), episodes=episodes, seed=0)
        rows[policy] = summary
    s = SCENARIOS[name]
    env = make_env(name)
    out = {
        "env_id": s.env_id,
        "duration": env.unwrapped.config["duration"],
        "policies": rows,
        "vehicles_behind": env.unwrapped.config.get("vehicles_behind", 0),
        "about": s.about,
    }
    if name in ("highway-fast", "highway", "corridor"):  # what the batched simulator models
        print(f"  constant speeds ({CONSTANT_EPISODES} episodes each, batched simulator) ...", flush=True)
        env.reset(seed=0)
        limit = float(env.unwrapped.road.network.lanes_list()[0].speed_limit)
        out["constant_speeds"] = {
            f"{share * limit:.1f}": evaluate(
                name, ConstantSpeed(share * limit), episodes=CONSTANT_EPISODES, seed=0, simulator="batched"
            )[1]
            for share in CONSTANT_SPEEDS
        }
        out["speed_limit"] = limit
    env.close()
    if name == "corridor":
        out["routes"] = {}
        for label, route in ROUTES.items():
            print(f"  route {label} ...", flush=True)
            env = make_env(name, {"route": route})
            out["routes"][label] = {
                "route": route,
                "length_m": round(env.unwrapped.length, 1),
                "lanes": [s["lanes"] for s in env.unwrapped.config["corridor"]],
                "duration": env.unwrapped.config["duration"],
                "policies": {
                    p: evaluate(name, policy_of(p), episodes=args.episodes, seed=0, overrides={"route": route})[1]
                    for p in BASELINES
                },
            }
            env.close()
    return out


def measure(args) -> dict:
    command = " ".join(["python", "benchmarks/tactical_baselines.py", *sys.argv[1:]])
    if args.env:  # re-measure these scenarios, keep everything else as the last whole run measured it
        out = json.loads((args.results / "tactical.json").read_text())
        for name in args.env:
            out["scenarios"][name] = measure_scenario(name, args)
            out["throughput"] = [row for row in out["throughput"] if row["scenario"] != name] + throughput(
                [name], seconds=args.seconds
            )
        out.setdefault("updates", []).append({"command": command, "scenarios": list(args.env)})
        return out
    out = {"scenarios": {}, "steering": [], "throughput": []}
    for name in SCENARIOS:
        out["scenarios"][name] = measure_scenario(name, args)
    print("steering ranges ...", flush=True)
    for r in STEERING:
        _, summary = evaluate(
            "highway-fast",
            IDMDriver(),
            episodes=args.episodes,
            seed=0,
            overrides={"action": {"steering_range": [-r, r]}},
        )
        out["steering"].append({"range": r, **summary})
    print("throughput ...", flush=True)
    out["throughput"] = throughput(seconds=args.seconds)
    out["config"] = COMMON
    out["environment"] = run_environment()
    out["command"] = command
    return out


def lateral_acceleration(steering: float, speed: float) -> float:
    """Lateral acceleration [m/s²] of highway-env's kinematic bicycle (length 5 m) at a steering angle [rad]."""
    beta = np.arctan(0.5 * np.tan(steering))
    return float(speed * speed * np.sin(beta) / 2.5)


def report(d: dict) -> str:
    lines = [
        "# Tactical level: highway scenarios, baselines and the reward audit",
        "",
        f"Measured by `{d['command']}`; every figure below is computed from `results/tactical.json`, which that "
        f"command wrote. Machine: {d['environment']['cpus']} CPUs, Python {d['environment']['python']}, load "
        f"average {d['environment']['loadavg_1min_end']} at the end.",
        *[
            f"Re-measured later by `{u['command']}` (in the same JSON): {', '.join(u['scenarios'])}."
            for u in d.get("updates", [])
        ],
        "",
        "Each scenario is a highway-env environment with continuous actions (acceleration, steering), 5 Hz "
        "decisions, speeds 0-40 m/s and the tactical reward (`navtactic/highway/reward.py`), whose terms are:",
        "",
        "- `progress`, each step: the forward speed v along the lane above the floor f times the lane's speed "
        "limit, over the rest of the limit, clipped to [-1, 1], times the step's share of the time limit T: "
        "clip((v - f·limit) / ((1 - f)·limit), -1, 1)·dt/T. A whole episode at the limit earns 1.0, at the floor "
        "0; slower, standing or against the lane costs. The floor (config `progress_floor`) is 0.6 on the "
        "highways and 0.85 on the corridor, whose traffic flows near the limits. On the corridor the episode "
        "ends at the route's end, so a route's return is its length less the floor speed times the time taken: "
        "a faster finish earns more, and a drive that does not finish pays for its slowness until the time "
        "limit.",
        "- `collision`: -2 once, and the episode ends (more than any drive earns).",
        "- `offroad`: -2 once, and the episode ends.",
        "",
        "The evaluation figures do not depend on the reward: collision and off-road rates, forward speed, "
        "progress and route completion. Figures are means over the evaluation episodes (the same seeds for "
        "every policy) with 95% intervals in brackets: Clopper-Pearson's exact binomial interval for a rate (a "
        "share of episodes), the bootstrap interval of the mean for every other figure; speeds are forward speeds "
        "along the lane.",
        "",
    ]
    behind = [
        f"{n} ({d['scenarios'][n]['vehicles_behind']})"
        for n in SCENARIOS
        if d["scenarios"].get(n, {}).get("vehicles_behind")
    ]
    if behind:
        lines += [
            "Traffic also comes from behind: in " + ", ".join(behind) + " that many vehicles start behind the "
            "ego (highway-env spawns every vehicle ahead of it, its issue #312, so braking was always safe).",
            "",
        ]
    lines += ["The learners on the same scenarios and seeds: `results/tactical-learners/summary.md`.", ""]
    for name in [n for n in SCENARIOS if n in d["scenarios"]]:  # the JSON's keys are sorted; report in order
        sc = d["scenarios"][name]
        route = "route_completion_rate" in sc["policies"]["idm"]
        lines += [
            f"## {name} (`{sc['env_id']}`, {sc['duration']:g} s)",
            "",
            *([sc["about"][0].upper() + sc["about"][1:] + ".", ""] if route else []),
            "| policy | episodes | return | collision rate | off-road rate | mean speed m/s | progress m |"
            + (" route completion |" if route else ""),
            "|---|---|---|---|---|---|---|" + ("---|" if route else ""),
        ]
        for policy in [*BASELINES, *HACKS]:
            s = sc["policies"][policy]
            kind = "" if policy in BASELINES else " (audit)"
            lines.append(
                f"| {policy}{kind} | {s['episodes']} | {interval(s, 'mean_return')} | "
                f"{interval(s, 'collision_rate', 100, 0, '%')} | {interval(s, 'offroad_rate', 100, 0, '%')} | "
                f"{interval(s, 'mean_speed', digits=1)} | {interval(s, 'mean_progress_m', digits=0)} |"
                + (f" {interval(s, 'route_completion_rate', 100, 0, '%')} |" if route else "")
            )
        if sc.get("routes"):
            lines += [
                "",
                "The corridor's routes (IDM+MOBIL and the lane keeper, the same seeds; "
                "`--net NET --from EDGE --to EDGE` picks one):",
                "",
                "| route | network, from, to | length m | lanes per edge | time limit s | policy | "
                "route completion | collision rate | mean speed m/s |",
                "|---|---|---|---|---|---|---|---|---|",
            ]
            for label, r in sc["routes"].items():
                where = f"{r['route']['net']}, {r['route']['from']}, {r['route']['to']}"
                lanes = (
                    ", ".join(map(str, r["lanes"]))
                    if len(r["lanes"]) <= 8
                    else (f"{min(r['lanes'])}-{max(r['lanes'])} over {len(r['lanes'])} edges")
                )
                for policy, s in r["policies"].items():
                    lines.append(
                        f"| {label} | {where} | {r['length_m']:,.0f} | {lanes} | {r['duration']:g} | "
                        f"{policy} | {interval(s, 'route_completion_rate', 100, 0, '%')} | "
                        f"{interval(s, 'collision_rate', 100, 0, '%')} | "
                        f"{interval(s, 'mean_speed', digits=1)} |"
                    )
        idm = sc["policies"]["idm"]["mean_return"]
        if sc.get("constant_speeds"):
            lines += [
                "",
                f"Constant speeds that ignore traffic (audit): the lane kept at one speed, never looking at traffic "
                f"(`ConstantSpeed`), {CONSTANT_EPISODES} episodes each on the batched simulator; the first is a "
                f"crawl at half of the {sc['speed_limit']:g} m/s speed limit.",
                "",
                "| speed m/s | return | share of IDM's return | collision rate | mean speed m/s |"
                + (" route completion |" if route else ""),
                "|---|---|---|---|---|" + ("---|" if route else ""),
            ]
            for speed, s in sc["constant_speeds"].items():
                share = f"{s['mean_return'] / idm:.0%}" if s["mean_return"] > 0 else "below 0"
                lines.append(
                    f"| {speed} | {interval(s, 'mean_return')} | {share} | "
                    f"{interval(s, 'collision_rate', 100, 1, '%')} | {interval(s, 'mean_speed', digits=1)} |"
                    + (f" {interval(s, 'route_completion_rate', 100, 0, '%')} |" if route else "")
                )
            best = max(sc["constant_speeds"].items(), key=lambda item: item[1]["mean_return"])
            lines += [
                "",
                f"The best of them ({best[0]} m/s) returns {best[1]['mean_return']:.2f}, "
                + (
                    f"{best[1]['mean_return'] / idm:.0%} of IDM's return (goal: under half)."
                    if 0 < best[1]["mean_return"] < 0.5 * idm
                    else "less than nothing (goal: under half of IDM's)."
                    if best[1]["mean_return"] <= 0
                    else "half of IDM's return or more (goal: under half)."
                ),
            ]
        level = [p for p in HACKS if sc["policies"][p]["mean_return"] >= 0.5 * idm]
        lines += [
            "",
            "Every audit policy returns less than half of IDM's return here."
            if not level
            else f"Audit policies that return at least half of IDM's here: {', '.join(level)}; their progress and "
            "speed show what they did (progress above the speed limit is not paid, so driving flat out "
            "without a crash earns the most any drive can).",
        ]
        lines.append("")
    steer = d["config"]["action"]["steering_range"][1]
    lines += [
        "## Policy frequency and steering range",
        "",
        f"Decisions at {d['config']['policy_frequency']} Hz (highway-env's default is 1 Hz, where one "
        "steering command holds for a whole second, long enough to cross a lane) and a steering range of "
        f"±{steer:g} rad (highway-env's default ±π/4). In highway-env's kinematic model a steering angle δ "
        "turns the car at v·sin(atan(tan(δ)/2))/2.5 m rad/s, so at 25 m/s the full range gives "
        f"{lateral_acceleration(steer, 25.0):.1f} m/s² of lateral acceleration. The table shows IDM+MOBIL "
        "driving the ego through the action space with three ranges: the scenarios take the smallest with "
        "which it kept to the road in every episode; more range only lets random actions leave the road "
        "sooner. "
        "Learners discount 0.8 per second (highway-env's scripts: γ = 0.8 at 1 Hz), 0.8^(1/5) a step.",
        "",
        "| steering range rad | episodes | return | collision rate | off-road rate | mean speed m/s |",
        "|---|---|---|---|---|---|",
    ]
    for s in d["steering"]:
        lines.append(
            f"| ±{s['range']:g} | {s['episodes']} | {interval(s, 'mean_return')} | "
            f"{interval(s, 'collision_rate', 100, 0, '%')} | {interval(s, 'offroad_rate', 100, 0, '%')} | "
            f"{interval(s, 'mean_speed', digits=1)} |"
        )
    lines += [
        "",
        "## Steps per second",
        "",
        "Random actions, one process, resets included: the scenario as navtactic configures it (continuous "
        "actions at 5 Hz, the tactical reward) and stock highway-env with its own defaults (discrete "
        "meta-actions at 1 Hz, so one of its steps is five of ours in simulated time).",
        "",
        "| scenario | navtactic steps/s | stock env | stock steps/s |",
        "|---|---|---|---|",
    ]
    for t in d["throughput"]:
        stock_cells = (
            f"`{t['reference_id']}` | {t['reference_steps_per_s']:,.1f}"
            if t["reference_id"]
            else "— (no stock twin) | —"
        )
        lines.append(f"| {t['scenario']} | {t['navtactic_steps_per_s']:,.0f} | {stock_cells} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=20, help="evaluation episodes of each baseline")
    ap.add_argument("--audit-episodes", type=int, default=5, help="episodes of each audit policy")
    ap.add_argument("--seconds", type=float, default=5.0, help="time of each throughput measurement")
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument(
        "--env",
        action="append",
        choices=list(SCENARIOS),
        help="re-measure only this scenario (repeatable) and keep the rest of the JSON",
    )
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    print(f"wrote {measured_report(args.results, 'tactical', lambda: measure(args), report, args.report_only)}")


if __name__ == "__main__":
    main()
