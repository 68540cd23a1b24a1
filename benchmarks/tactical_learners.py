"""Every tactical learner and baseline on highway-fast, on the batched simulator and on the corridor (the A10KW
route), on the same evaluation seeds; writes results/tactical-learners.md and .json.

The runs are the cells of ``scenarios/tactical-learners.toml``, run (or reused) by the batch runner: each
policy trained once per seed, then driven on stock highway-env (experiment ``highway-fast``), on the batched
simulator (``batched``) and on the corridor (``corridor``), its own experiment's and the others' through
``trained_in``; baselines drive the same episodes. This script gathers the figures from the batch folder (the
cells' evaluation rows, the policies' sidecars: training steps and seconds) into the JSON and renders the
report from it. Run from the project root:

    python benchmarks/tactical_learners.py --workers 2        # into runs/tactical-learners, then the report
    python benchmarks/tactical_learners.py --only corridor    # one experiment: tactical-learners-corridor.md
    python benchmarks/tactical_learners.py --report-only      # rebuild the .md from the JSON

The batch runner keeps what is done: stopped and started again, the command trains and evaluates only what is
missing (a training resumes from its checkpoint). ``--only EXPERIMENT`` runs that experiment's cells, which
train the policies it drives from the other experiments (``trained_in``), into a folder of its own.

Every figure in the report comes from the JSON this command wrote (the committed one was measured by this
script's earlier form, which trained and evaluated the same runs with ``navtactic tactical train`` and
``eval``; its report says so).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

from navtactic.artifacts import atomic_write_json, atomic_write_text
from navtactic.batch.runner import run_batch
from navtactic.batch.store import machine, read_batch, read_cell
from navtactic.errors import NavtacticError
from navtactic.highway.evaluation import Episode, summarise
from navtactic.highway.evaluation import format_interval as interval
from navtactic.stats import format_mean_std

SCENARIO = Path("scenarios/tactical-learners.toml")
STOCK, BATCHED, CORRIDOR = "highway-fast", "batched", "corridor"
"""The scenario's experiments: where a policy drives (stock highway-env, the batched simulator, the corridor)."""
EVALUATIONS = {STOCK: "evaluation", BATCHED: "batched_evaluation", CORRIDOR: "corridor_evaluation"}
ENV = "highway-fast"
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


# -- the figures of a batch folder ----------------------------------------------------------------
def cell_summary(out: Path, cell: dict) -> dict:
    """One cell's evaluation as `navtactic tactical eval --json` gives it: the means over its episode rows
    with their 95% intervals, and the wall time of the evaluation."""
    data = read_cell(out, cell["key"])
    if data is None:
        where = f"{cell['experiment']}/{cell['policy']}" + ("" if cell["seed"] is None else f" seed {cell['seed']}")
        raise NavtacticError(f"{out} holds no finished cell {cell['key']} ({where}); run the batch again.")
    fields = set(Episode.__dataclass_fields__)
    episodes = [Episode(**{k: v for k, v in row.items() if k in fields}) for row in data["rows"]]
    task = cell["evaluation"].get("env") or cell["evaluation"].get("baseline") or cell["train"]
    return {
        "env": task["scenario"],
        "simulator": task["simulator"],
        **summarise(episodes),
        "eval_seconds": data["seconds"]["eval"],
    }


def group_name(experiments: dict, experiment: str, policy: str) -> str:
    """The runs of one trained policy: the name the highway-fast experiment gives the policy that drives it
    there (``sac``, ``sac-batched``, ``neat-ep32``), else POLICY-EXPERIMENT (``sac-corridor``)."""
    for name, p in experiments.get(STOCK, {}).get("policies", {}).items():
        source = p.get("trained_in") or {"experiment": STOCK, "policy": name}
        if (source["experiment"], source["policy"]) == (experiment, policy):
            return name
    return f"{policy}-{experiment}"


def gather(out: Path, command: list[str]) -> dict:
    """The report's JSON from the batch folder ``out`` of the scenario: one run per trained policy (its
    sidecar's training steps and seconds, its evaluation in each experiment that drives it), the baselines."""
    record = read_batch(out)
    experiments = next(iter(record["scenarios"].values()))["scenario"]["experiments"]
    runs: dict[str, dict] = {}  # by training key, in the order of the cells that train them
    baselines: dict[str, dict] = {STOCK: {}, CORRIDOR: {}}
    for cell in record["cells"]:
        if cell["train"] is None:
            if cell["experiment"] in baselines:
                baselines[cell["experiment"]][cell["policy"]] = cell_summary(out, cell) | {"policy": cell["policy"]}
            continue
        run = runs.setdefault(cell["train_key"], {"cells": []})
        run["cells"].append(cell)
        if "env" not in cell["evaluation"]:  # the cell that trains it, in its own experiment
            run["trained"] = cell
    rows = []
    for train_key, run in runs.items():
        trained = run.get("trained") or run["cells"][0]
        t = trained["train"]
        source = experiments.get(trained["experiment"], {}).get("policies", {}).get(trained["policy"], {})
        if "trained_in" in source and source["trained_in"]:  # trained in an experiment this run left out
            trained = {**trained, **source["trained_in"]}
        group = group_name(experiments, trained["experiment"], trained["policy"])
        sidecar = json.loads((out / "policies" / train_key / "policy.json").read_text(encoding="utf-8"))
        options = dict(t["options"])
        minutes = options.pop("minutes", None)
        row = {
            "name": f"{group}-s{trained['seed']}",
            "algo": trained["algo"],
            "seed": trained["seed"],
            **({"minutes": minutes} if minutes is not None else {}),
            **({"set": options} if options else {}),
            **({"steps": t["steps"]} if t["steps"] is not None else {}),
            **({"sim": "batched"} if t["simulator"] == "batched" else {}),
            **({"env": CORRIDOR} if t["scenario"] == "corridor" else {}),
            "experiment": trained["experiment"],
            "policy": trained["policy"],
            "train_key": train_key,
            "train_seconds": sidecar["train_seconds"],
            "train_steps": sidecar["train_steps"],
            "steps_per_second": round(sidecar["train_steps"] / sidecar["train_seconds"], 1)
            if sidecar["train_seconds"]
            else None,
        }
        for experiment, field in EVALUATIONS.items():
            there = [c for c in run["cells"] if c["experiment"] == experiment]
            row[field] = cell_summary(out, there[0]) | {"policy": row["name"]} if there else None
        rows.append(row)

    def episodes(experiment: str) -> int | None:  # the scenario's, whether or not --only ran the experiment
        return experiments.get(experiment, {}).get("eval", {}).get("episodes")

    return {
        "command": " ".join(command),
        "scenario": next(iter(record["scenarios"].values()))["file"],
        "batch": str(out),
        "only": record.get("only"),
        "env": experiments.get(STOCK, {}).get("env", {}).get("scenario", ENV),
        "episodes": episodes(STOCK),
        "corridor_episodes": episodes(CORRIDOR),
        "runs": rows,
        "baselines": baselines[STOCK],
        "corridor_baselines": baselines[CORRIDOR],
        "environment": {**machine(), "python": platform.python_version()},
    }


def measure(only: list[str] | None, workers: int, scenario: Path = SCENARIO, out: Path | None = None) -> dict:
    """Run (or reuse) the scenario's cells, ``only`` those experiments if given, and gather the report's JSON."""
    command = ["python", "benchmarks/tactical_learners.py", *sys.argv[1:]]
    result = run_batch([scenario], out=out, workers=workers, only=only, command=command)
    return gather(Path(result["out"]), command)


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
    if "batch" in d:  # gathered from a batch folder of the scenario
        measured = (
            f"Measured by `{d['command']}`, which ran the cells of `{d['scenario']}` through the batch runner "
            f"into `{d['batch']}`; every figure below is computed from "
            f"`{d.get('json', 'results/tactical-learners.json')}`, which that command "
            "gathered there from the cells' evaluation rows and the policies' sidecars. Machine: "
            f"{d['environment'].get('cpu', 'processor not recorded')}, {d['environment']['cpus']} CPUs, Python "
            f"{d['environment']['python']}. A run's budget is wall time on one core, so its steps show how far it "
            "got."
        )
    else:  # measured by this script's earlier form, which ran `navtactic tactical train` and `eval` itself
        measured = (
            f"Measured by {', '.join(f'`{c}`' for c in d.get('commands', [d['command']]))}; every figure below "
            "is computed from `results/tactical-learners.json`, "
            f"which {'those commands' if len(d.get('commands', [])) > 1 else 'that command'} wrote. "
            f"Machine: {d['environment']['cpus']} CPUs, Python "
            f"{d['environment']['python']}. Runs trained two at a time, at times beside evaluations and other "
            "benchmarks: a run's budget is wall time, so its steps show how far it got."
        )
    lines = [
        "# Tactical learners on highway-fast and the corridor",
        "",
        measured,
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
        + ("(experiment `batched`)" if "batch" in d else "(`tactical eval --sim batched`)")
        + ", with the wall time of each evaluation where it was recorded.",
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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2, help="cells side by side, one core each")
    parser.add_argument(
        "--only",
        action="append",
        metavar="EXPERIMENT",
        help="run only these experiments of the scenario (highway-fast, batched, corridor); the report is then "
        "tactical-learners-EXPERIMENT.md and .json",
    )
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = parser.parse_args()
    stem = "tactical-learners" + "".join(f"-{e}" for e in sorted(set(args.only or ())))
    md, js = args.results / f"{stem}.md", args.results / f"{stem}.json"
    try:
        data = json.loads(js.read_text(encoding="utf-8")) if args.report_only else measure(args.only, args.workers)
    except NavtacticError as exc:
        sys.exit(f"error: {exc}")
    if not args.report_only:
        data["json"] = js.as_posix()
        atomic_write_json(js, data)
    atomic_write_text(md, report(data))
    print(f"wrote {md}")


if __name__ == "__main__":
    main()
