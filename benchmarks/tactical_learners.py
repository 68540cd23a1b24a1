"""Every tactical learner and baseline on highway-fast and on the corridor (the A10KW route), on the same
evaluation seeds; writes results/tactical-learners.md and .json.

Run from the project root:

    python benchmarks/tactical_learners.py                  # trains what is missing, evaluates, reports
    python benchmarks/tactical_learners.py --parallel 1     # one run at a time
    python benchmarks/tactical_learners.py --report-only    # rebuild the .md from the JSON
    python benchmarks/tactical_learners.py --only neat-ep32   # these groups only; the JSON keeps the rest

Each run is `navtactic tactical train` in its own process (``--parallel`` at a time, one core each),
into ``--work``/<run>; a finished run (its ``policy.json`` exists) is kept, a run with a checkpoint is
resumed, anything else starts afresh, so the command can be stopped and started again. Every policy
is then evaluated with `navtactic tactical eval` on the same ``--episodes`` evaluation seeds (disjoint
from every training seed); baselines drive the same episodes. On the corridor every policy drives the
same ``--corridor-episodes``: those trained there, and those trained on highway-fast as they are.
Every figure in the report comes from the JSON this command wrote.

The same runs are ``scenarios/tactical-learners.toml`` for the batch runner (``navtactic run
scenarios/tactical-learners.toml --workers 2``), which will replace this script once its summary is committed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from navtactic.artifacts import atomic_write_json, atomic_write_text
from navtactic.highway.evaluation import format_interval as interval
from navtactic.stats import format_mean_std

ENV = "highway-fast"
NEAT_BATCHED = {"episodes": 16, "validation_episodes": 100, "neat_set": ["NEAT.pop_size=100"]}
"""NEAT on the batched simulator: 16 episodes a genome and 100 to judge each generation's best (each
costs a second at most there), a population of 100."""
RUNS = [
    *[{"name": f"sac-s{s}", "algo": "sac", "seed": s, "minutes": 30} for s in range(3)],
    # a longer horizon: γ = 0.99 a step (0.95 a second) instead of 0.8 a second
    {"name": "sac-gamma99-s0", "algo": "sac", "seed": 0, "minutes": 30, "set": {"gamma": 0.99}},
    *[{"name": f"dqn-s{s}", "algo": "dqn", "seed": s, "minutes": 10} for s in range(3)],
    *[{"name": f"neat-s{s}", "algo": "neat", "seed": s, "minutes": 10} for s in range(3)],
    {"name": "td3-s0", "algo": "td3", "seed": 0, "minutes": 10},
    {"name": "ppo-s0", "algo": "ppo", "seed": 0, "minutes": 10},
    # highway-env's scripts/sb3_highway_dqn.py as it is (1 Hz, γ = 0.8, 20,000 steps), in our scenario
    {"name": "dqn-meta-s0", "algo": "dqn-meta", "seed": 0},
    # on the corridor itself: the default route, 2.75 km of the A10 ring
    *[{"name": f"sac-corridor-s{s}", "algo": "sac", "seed": s, "minutes": 30, "env": "corridor"} for s in range(3)],
    # NEAT trained on the batched simulator (issue 10): a generation's episodes at once, highway-env's dynamics
    *[
        {"name": f"neat-batched-s{s}", "algo": "neat", "seed": s, "minutes": 30, "sim": "batched", "set": NEAT_BATCHED}
        for s in range(3)
    ],
    # SAC on the batched simulator: 16 roads at once, 16 gradient steps per batch of 16 transitions (as many
    # updates per transition as sac-s*); the clock stops it, so the step budget is only a cap
    *[
        {
            "name": f"sac-batched-s{s}",
            "algo": "sac",
            "seed": s,
            "minutes": 30,
            "steps": 3_000_000,
            "sim": "batched",
            "set": {"n_envs": 16, "gradient_steps": 16},
        }
        for s in range(3)
    ],
    # DQN on the batched simulator: 16 roads at once, 16 gradient steps per batch (as many updates per transition
    # as dqn-s* and dqn-meta-s0), the same budgets
    *[
        {
            "name": f"dqn-batched-s{s}",
            "algo": "dqn",
            "seed": s,
            "minutes": 10,
            "sim": "batched",
            "set": {"n_envs": 16, "gradient_steps": 16},
        }
        for s in range(3)
    ],
    {
        "name": "dqn-meta-batched-s0",
        "algo": "dqn-meta",
        "seed": 0,
        "sim": "batched",
        "set": {"n_envs": 16, "gradient_steps": 16},
    },
    # NEAT on the batched simulator with twice as many episodes a genome: a less noisy fitness, fewer generations
    # (a screen on one seed: it drove as neat-batched does, so seeds 1 and 2 were not trained)
    {
        "name": "neat-ep32-s0",
        "algo": "neat",
        "seed": 0,
        "minutes": 30,
        "sim": "batched",
        "set": {**NEAT_BATCHED, "episodes": 32},
    },
    # the fitness weighs the drive's progress twice (penalties as they are): more speed for more risk (a screen)
    {
        "name": "neat-pw2-s0",
        "algo": "neat",
        "seed": 0,
        "minutes": 30,
        "sim": "batched",
        "set": {**NEAT_BATCHED, "progress_weight": 2.0},
    },
]
CORRIDOR = "corridor"
BASELINES = ("idm", "lane")
LABELS = {
    "sac": "SAC",
    "sac-gamma99": "SAC, γ = 0.99 a step",
    "td3": "TD3",
    "ppo": "PPO",
    "dqn": "DQN (quantized actions, the thesis's MLP-DQN)",
    "dqn-meta": "highway-env's SB3 DQN script on meta-actions at 1 Hz (the reference setup)",
    "neat": "NEAT",
    "neat-batched": "NEAT trained on the batched simulator",
    "neat-ep32": "NEAT on the batched simulator, 32 episodes a genome",
    "neat-pw2": "NEAT on the batched simulator, progress weighed twice in the fitness",
    "sac-batched": "SAC trained on the batched simulator (16 roads at once)",
    "dqn-batched": "DQN (quantized actions) trained on the batched simulator",
    "dqn-meta-batched": "highway-env's SB3 DQN script on meta-actions, trained on the batched simulator",
    "idm": "IDM+MOBIL",
    "lane": "lane keeper",
    "sac-corridor": "SAC trained on the corridor",
}


def navtactic(*args: str) -> list[str]:
    return [sys.executable, "-m", "navtactic", *map(str, args)]


def train_command(run: dict, out: Path, resume: bool) -> list[str]:
    args = [
        "tactical",
        "train",
        "--algo",
        run["algo"],
        "--env",
        run.get("env", ENV),
        "--seed",
        run["seed"],
        "--out",
        out,
        "--no-progress",
        "--json",
    ]
    if "minutes" in run:
        args += ["--minutes", run["minutes"]]
    if "steps" in run:
        args += ["--steps", run["steps"]]
    if "sim" in run:
        args += ["--sim", run["sim"]]
    for key, value in run.get("set", {}).items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    for key, value in run.get("env_set", {}).items():
        args += ["--env-set", f"{key}={json.dumps(value)}"]
    return navtactic(*args, *(["--resume"] if resume else []))


def resumable(out: Path) -> bool:
    return (out / "checkpoint" / "checkpoint.json").is_file() or (out / "checkpoint.json").is_file()


def claim(lock: Path) -> bool:
    """Take ``lock`` for this process unless a live process holds it (two benchmark commands on one
    work folder share the runs out); a lock of a process that has ended is taken over."""
    try:
        holder = int(lock.read_text().strip())
        os.kill(holder, 0)
        return holder == os.getpid()
    except (OSError, ValueError):
        pass
    lock.write_text(str(os.getpid()))
    return True


def run_pool(commands: list[tuple[str, list[str], Path]], parallel: int) -> None:
    """Run ``(name, command, log)`` entries, ``parallel`` at a time, each under its lock (entries another
    live process holds are left to it); a failure stops the benchmark."""
    waiting, running = list(commands), []
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    while waiting or running:
        while waiting and len(running) < parallel:
            name, command, log = waiting.pop(0)
            if not claim(log.with_suffix(".lock")):
                print(f"  {name} runs in another process", flush=True)
                continue
            print(f"  start {name}", flush=True)
            running.append(
                (
                    name,
                    subprocess.Popen(command, stdout=log.open("w"), stderr=subprocess.STDOUT, env=env),
                    log,
                    time.perf_counter(),
                )
            )
        time.sleep(2)
        for entry in list(running):
            name, proc, log, started = entry
            if proc.poll() is None:
                continue
            running.remove(entry)
            log.with_suffix(".lock").unlink(missing_ok=True)
            if proc.returncode != 0:
                tail = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-1:]
                for _, other, _, _ in running:
                    other.terminate()
                raise SystemExit(f"{name} failed ({tail[0] if tail else 'no output'}); see {log}.")
            print(f"  done  {name} ({time.perf_counter() - started:.0f} s)", flush=True)


def measure(args, runs: list[dict], baselines: tuple[str, ...]) -> dict:
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    training = []
    for run in runs:
        out = work / run["name"]
        if (out / "policy.json").is_file():
            continue
        resume = resumable(out)
        if out.exists() and not resume:
            import shutil

            shutil.rmtree(out)
        training.append((run["name"], train_command(run, out, resume), work / f"{run['name']}.train.log"))
    print(f"training {len(training)} of {len(runs)} runs ...", flush=True)
    run_pool(training, args.parallel)
    unfinished = [r["name"] for r in runs if not (work / r["name"] / "policy.json").is_file()]
    if unfinished:
        raise SystemExit(f"{', '.join(unfinished)} still train in another process; run this command again after.")
    evaluations, targets = [], {}
    on_highway = [r["name"] for r in runs if r.get("env", ENV) == ENV]
    for env, names, episodes, tag in (
        (ENV, on_highway, args.episodes, "eval"),
        (CORRIDOR, [r["name"] for r in runs], args.corridor_episodes, "corridor"),
        (ENV, on_highway, args.episodes, "batched"),
    ):
        for name in names + ([] if tag == "batched" else list(baselines)):  # the drivers read highway-env's road
            target = work / f"{name}.{tag}-{episodes}.json"
            targets[(tag, name)] = target
            if target.is_file():
                continue
            what = ["--baseline", name] if name in BASELINES else [work / name]
            sim = ["--sim", "batched"] if tag == "batched" else []
            evaluations.append(
                (
                    f"{name} on {env} ({tag})",
                    [*navtactic("tactical", "eval", *what, "--env", env, "--episodes", episodes, *sim, "--json")],
                    work / f"{name}.{tag}.log",
                )
            )
    print(f"{len(evaluations)} evaluations ...", flush=True)
    run_pool(evaluations, args.parallel)
    out = {
        "command": " ".join(["python", "benchmarks/tactical_learners.py", *sys.argv[1:]]),
        "env": ENV,
        "episodes": args.episodes,
        "corridor_episodes": args.corridor_episodes,
        "runs": [],
        "baselines": {},
        "corridor_baselines": {},
        "environment": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "loadavg_1min_end": round(os.getloadavg()[0], 2),
        },
    }
    for (tag, name), target in targets.items():
        if not target.is_file():  # the evaluation's JSON line is the last line of its log
            log = work / f"{name}.{tag}.log"
            lines = log.read_text(encoding="utf-8").strip().splitlines()
            try:
                json.loads(lines[-1])
            except (IndexError, json.JSONDecodeError):
                raise SystemExit(f"{name} is still evaluated elsewhere; run this command again after.") from None
            atomic_write_text(target, lines[-1] + "\n")

    def evaluation(tag: str, name: str) -> dict | None:
        target = targets.get((tag, name))
        return json.loads(target.read_text(encoding="utf-8")) | {"policy": name} if target else None

    for run in runs:
        sidecar = json.loads((work / run["name"] / "policy.json").read_text(encoding="utf-8"))
        out["runs"].append(
            {
                **run,
                "train_seconds": sidecar["train_seconds"],
                "train_steps": sidecar["train_steps"],
                "evaluation": evaluation("eval", run["name"]),
                "corridor_evaluation": evaluation("corridor", run["name"]),
                "batched_evaluation": evaluation("batched", run["name"]),
            }
        )
    for name in baselines:
        out["baselines"][name] = evaluation("eval", name)
        out["corridor_baselines"][name] = evaluation("corridor", name)
    return out


FIGURES = (
    ("collision rate", "collision_rate", 100, "%", 1),
    ("off-road rate", "offroad_rate", 100, "%", 1),
    ("mean speed m/s", "mean_speed", 1, "", 1),
    ("return", "mean_return", 1, "", 2),
    ("progress m", "mean_progress_m", 1, "", 0),
)


def group_of(run: dict) -> str:
    """Runs of one learner and setup: the name without its seed."""
    return run["name"].rsplit("-s", 1)[0]


def report(d: dict) -> str:
    groups: dict[str, list[dict]] = {}
    for run in d["runs"]:
        if run.get("evaluation"):
            groups.setdefault(group_of(run), []).append(run)
    lines = [
        "# Tactical learners on highway-fast and the corridor",
        "",
        f"Measured by {', '.join(f'`{c}`' for c in d.get('commands', [d['command']]))}; every figure below "
        "is computed from `results/tactical-learners.json`, "
        f"which {'those commands' if len(d.get('commands', [])) > 1 else 'that command'} wrote. "
        f"Machine: {d['environment']['cpus']} CPUs, Python "
        f"{d['environment']['python']}. Runs trained two at a time, at times beside evaluations and other "
        "benchmarks: a run's budget is wall time, so its steps show how far it got.",
        "",
        f"The scenario is `{d['env']}` as `results/tactical.md` describes it (continuous actions at 5 Hz, the "
        "tactical reward, a quarter of the traffic starting behind the ego). Every policy drove the same "
        f"{d['episodes']} evaluation episodes (seeds disjoint from every training seed), deterministically. "
        "Learners with several training seeds: mean ± std over the seeds of each seed's figure over the "
        "evaluation episodes; one seed or a baseline: the figure with its 95% bootstrap interval over the "
        "episodes.",
        "",
        "| policy | training seeds | training time | training steps | collision rate | off-road rate | "
        "mean speed m/s | return | progress m |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for group, runs in groups.items():
        minutes = [r["train_seconds"] / 60 for r in runs]
        steps = [r["train_steps"] for r in runs]
        cells = []
        for _, key, scale, unit, digits in FIGURES:
            if len(runs) > 1:
                cells.append(format_mean_std([r["evaluation"][key] for r in runs], scale, digits, unit))
            else:
                cells.append(interval(runs[0]["evaluation"], key, scale, digits, unit))
        lines.append(
            f"| {LABELS.get(group, group)} (`{runs[0]['algo']}`) | {len(runs)} | {np.mean(minutes):.1f} min "
            f"| {np.mean(steps):,.0f} | " + " | ".join(cells) + " |"
        )
    for name, evaluation in d["baselines"].items():
        cells = [interval(evaluation, key, scale, digits, unit) for _, key, scale, unit, digits in FIGURES]
        lines.append(f"| {LABELS.get(name, name)} (`{name}`) | — | — | — | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Per run",
        "",
        "Each run's evaluation on stock highway-env and the same episodes on the batched simulator "
        "(`tactical eval --sim batched`), with the wall time of each evaluation where it was recorded.",
        "",
        "| run | training time | steps | collision rate | off-road rate | mean speed m/s | return | "
        "collision rate, batched simulator | mean speed, batched | evaluation s: stock / batched |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run in [r for r in d["runs"] if r.get("evaluation")]:
        e, b = run["evaluation"], run.get("batched_evaluation")
        seconds = " / ".join(f"{x['eval_seconds']:.0f}" if x and "eval_seconds" in x else "—" for x in (e, b))
        batched = [interval(b, "collision_rate", 100, 1, "%"), interval(b, "mean_speed", 1, 1)] if b else ["—", "—"]
        lines.append(
            f"| {run['name']} | {run['train_seconds'] / 60:.1f} min | {run['train_steps']:,} | "
            f"{interval(e, 'collision_rate', 100, 1, '%')} | {interval(e, 'offroad_rate', 100, 1, '%')} | "
            f"{interval(e, 'mean_speed', 1, 1)} | {interval(e, 'mean_return')} | {batched[0]} | "
            f"{batched[1]} | {seconds} |"
        )
    lines += ["", "## Goals", ""]
    sac = groups.get("sac", [])
    idm = d["baselines"].get("idm")
    if sac and idm:
        collision = [100 * r["evaluation"]["collision_rate"] for r in sac]
        offroad = [100 * r["evaluation"]["offroad_rate"] for r in sac]
        speed = [r["evaluation"]["mean_speed"] for r in sac]
        minutes = max(r["train_seconds"] for r in sac) / 60
        checks = [
            (
                f"SAC collision rate ≤ 5% on every seed: {', '.join(f'{c:.1f}%' for c in collision)}",
                max(collision) <= 5,
            ),
            (
                f"and SAC kept to the road (off-road rate ≤ 5%, leaving the road is no way to avoid a collision): "
                f"{', '.join(f'{c:.1f}%' for c in offroad)}",
                max(offroad) <= 5,
            ),
            (
                f"SAC mean forward speed ≥ 24 m/s on every seed: {', '.join(f'{v:.1f}' for v in speed)} m/s",
                min(speed) >= 24,
            ),
            (f"SAC trained in ≤ 30 minutes: the longest run took {minutes:.1f} min", minutes <= 30.5),
            (
                f"SAC ahead of IDM+MOBIL on speed ({idm['mean_speed']:.1f} m/s) at no more than its collision rate "
                f"plus two points ({100 * idm['collision_rate'] + 2:.1f}%)",
                min(speed) > idm["mean_speed"] and max(collision) <= 100 * idm["collision_rate"] + 2,
            ),
        ]
        lines += [f"- {'met' if ok else 'not met'}: {text}" for text, ok in checks]
    for group in ("neat-batched", "neat-ep32", "neat-pw2"):
        neat = groups.get(group, [])
        if not (neat and idm):
            continue
        collision = [100 * r["evaluation"]["collision_rate"] for r in neat]
        speed = [r["evaluation"]["mean_speed"] for r in neat]
        minutes = max(r["train_seconds"] for r in neat) / 60
        ok = max(collision) <= 5 and min(speed) >= idm["mean_speed"] and minutes <= 30.5
        lines.append(
            f"- {'met' if ok else 'not met'}: {LABELS[group]} in ≤ 30 minutes "
            f"(longest {minutes:.1f} min), evaluated on stock highway-env: collision rate ≤ 5% "
            f"({', '.join(f'{c:.1f}%' for c in collision)}) at a mean speed at least IDM+MOBIL's "
            f"{idm['mean_speed']:.1f} m/s ({', '.join(f'{v:.1f}' for v in speed)} m/s) on every seed"
        )

    def brief(runs: list[dict]) -> str:
        return (
            f"{np.mean([r['train_seconds'] for r in runs]) / 60:.1f} min, "
            f"{np.mean([r['train_steps'] for r in runs]):,.0f} steps, "
            f"{format_mean_std([r['evaluation']['collision_rate'] for r in runs], 100, 1, '%')} collisions at "
            f"{format_mean_std([r['evaluation']['mean_speed'] for r in runs], 1, 1, ' m/s')}"
        )

    for stock, what in (
        ("sac", "30 minutes of SAC"),
        ("dqn", "10 minutes of DQN (quantized actions)"),
        ("dqn-meta", "highway-env's DQN script (20,000 steps of meta-actions)"),
    ):
        if groups.get(stock) and groups.get(f"{stock}-batched"):
            lines.append(
                f"- what {what} buy (issue 10), over {len(groups[stock])} and "
                f"{len(groups[stock + '-batched'])} training seeds, evaluated on stock highway-env: "
                f"on highway-env {brief(groups[stock])}; on the batched simulator "
                f"{brief(groups[stock + '-batched'])}"
            )
    if d.get("corridor_baselines"):
        lines += corridor_report(d)
    return "\n".join(lines) + "\n"


CORRIDOR_FIGURES = (("route completion", "route_completion_rate", 100, "%", 0), *FIGURES[:3])


def corridor_report(d: dict) -> list[str]:
    """Every policy on the corridor: learners trained there and, as they are, those trained on highway-fast."""
    groups: dict[str, list[dict]] = {}
    for run in d["runs"]:
        if run.get("corridor_evaluation"):
            groups.setdefault(group_of(run), []).append(run)
    lines = [
        "",
        "## On the corridor",
        "",
        f"`navtactic/Corridor-v0` on its default route (2.75 km of the A10 motorway ring, 3-4 lanes, lanes that "
        f"end), {d['corridor_episodes']} evaluation episodes, the same for every policy. Learners trained on "
        "highway-fast drive it as they are (the same observation and actions on another road); "
        "`sac-corridor` trained on the corridor itself. Mean ± std over training seeds, or the figure with "
        "its 95% interval.",
        "",
        "| policy | trained on | training seeds | training steps | "
        + " | ".join(f[0] for f in CORRIDOR_FIGURES)
        + " |",
        "|---|---|---|---|" + "---|" * len(CORRIDOR_FIGURES),
    ]
    best = None
    for group, runs in groups.items():
        cells = []
        for _, key, scale, unit, digits in CORRIDOR_FIGURES:
            values = [r["corridor_evaluation"][key] for r in runs]
            cells.append(
                format_mean_std(values, scale, digits, unit)
                if len(runs) > 1
                else interval(runs[0]["corridor_evaluation"], key, scale, digits, unit)
            )
        completion = float(np.mean([r["corridor_evaluation"]["route_completion_rate"] for r in runs]))
        collision = float(np.mean([r["corridor_evaluation"]["collision_rate"] for r in runs]))
        if best is None or completion > best[1]:
            best = (group, completion, collision)
        lines.append(
            f"| {LABELS.get(group, group)} (`{runs[0]['algo']}`) | {runs[0].get('env', d['env'])} | "
            f"{len(runs)} | {np.mean([r['train_steps'] for r in runs]):,.0f} | " + " | ".join(cells) + " |"
        )
    for name, evaluation in d["corridor_baselines"].items():
        cells = [interval(evaluation, key, scale, digits, unit) for _, key, scale, unit, digits in CORRIDOR_FIGURES]
        lines.append(f"| {LABELS.get(name, name)} (`{name}`) | — | — | — | " + " | ".join(cells) + " |")
    if best:
        ok = best[1] >= 0.95 and best[2] <= 0.05
        lines += [
            "",
            f"- {'met' if ok else 'not met'}: the best learner on the corridor completes ≥ 95% of the "
            f"routes with ≤ 5% collisions: {LABELS.get(best[0], best[0])}, {100 * best[1]:.0f}% completed, "
            f"{100 * best[2]:.0f}% collisions (means over its seeds)",
        ]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", default="runs/tactical", help="Folder for the runs (kept between calls).")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--corridor-episodes", type=int, default=20)
    parser.add_argument("--parallel", type=int, default=2)
    parser.add_argument("--out", default="results")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument(
        "--only",
        action="append",
        metavar="GROUP",
        help="Train and evaluate only these groups of runs (a run's name without -sN); the other "
        "runs and the baselines keep their figures in the JSON.",
    )
    args = parser.parse_args()
    out = Path(args.out)
    if args.report_only:
        data = json.loads((out / "tactical-learners.json").read_text(encoding="utf-8"))
    elif args.only:
        unknown = sorted(set(args.only) - {group_of(r) for r in RUNS})
        if unknown:
            raise SystemExit(
                f"no runs in group {', '.join(unknown)}; groups: {', '.join(sorted({group_of(r) for r in RUNS}))}."
            )
        fresh = measure(args, [r for r in RUNS if group_of(r) in args.only], ())
        data = json.loads((out / "tactical-learners.json").read_text(encoding="utf-8"))
        done = {r["name"]: r for r in data["runs"]} | {r["name"]: r for r in fresh["runs"]}
        data["runs"] = [done[r["name"]] for r in RUNS if r["name"] in done]
        data["commands"] = sorted(set(data.get("commands", [data["command"]])) | {fresh["command"]})
        atomic_write_json(out / "tactical-learners.json", data)
    else:
        data = measure(args, RUNS, BASELINES)
        atomic_write_json(out / "tactical-learners.json", data)
    atomic_write_text(out / "tactical-learners.md", report(data))
    print(f"wrote {out / 'tactical-learners.md'}")


if __name__ == "__main__":
    main()
