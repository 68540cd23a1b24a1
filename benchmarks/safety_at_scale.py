"""Safety at scale: incidents per 1,000 km of every policy of a batch run, over many episodes on the batched
simulator, with exact Poisson intervals; writes results/safety-at-scale.md and .json.

Run from the project root, after `navtactic run` of a highway scenario file:

    python benchmarks/safety_at_scale.py --batch runs/tactical-residual --episodes 100000
    python benchmarks/safety_at_scale.py --batch runs/tactical-residual --policy idm --policy ppo-residual
    python benchmarks/safety_at_scale.py --report-only    # rebuild the .md from the JSON
    python benchmarks/safety_at_scale.py --batch runs/tactical-learners --policy dqn --split-seeds --add

Every policy the run evaluated on the batched simulator (its baselines that drive it, IDM+MOBIL, and each
trained policy, one per training seed) drives ``--episodes`` episodes of its scenario from the same
evaluation seeds (navtactic.highway.evaluation.episode_seeds, block ``--seed``), on the batched simulator.
The headline figure is incidents over the kilometres driven (forward progress along the lanes): the episodes that
end in a collision, or off the road without one (a car that crashes as it leaves the road counts once, as a
collision, as the reward prices it), and on a corridor in a missed lane; each kind is reported beside it, and
the policies are ranked by incidents. Every rate's 95% interval is Garwood's exact one for a Poisson count over
that exposure. A learner's row over its seeds pools their episodes. The episodes' ends are read from the
simulator's state (navtactic.highway.evaluation), never from the reward. With ``--add`` the rows the JSON
already holds of other policies stay (each row names the command that measured it), so policies trained at
different times join one table. Every figure in the report comes
from the JSON these commands wrote.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from navtactic.artifacts import measured_report, run_environment
from navtactic.highway.evaluation import INCIDENTS, incidents, per_1000_km, pool_counts

STEM = "safety-at-scale"


def batch_policies(batch: Path, experiments: list[str] | None) -> list[dict]:
    """The policies a batch run evaluated on the batched simulator: experiment, policy, seed, and where the
    trained policy lies (None for a baseline)."""
    found: dict[tuple, dict] = {}
    record = batch / "batch.json"  # every cell of the batch (a committed results folder keeps only this file)
    if not record.is_file():
        raise SystemExit(f"{batch} is not a batch folder of `navtactic run` (it has no batch.json).")
    for cell in json.loads(record.read_text(encoding="utf-8"))["cells"]:
        if cell["level"] != "highway" or (experiments and cell["experiment"] not in experiments):
            continue
        evaluation = cell["evaluation"]
        if "baseline" in evaluation:
            if evaluation["baseline"]["simulator"] != "batched":
                continue
            simulator = "batched"
        else:
            simulator = (evaluation.get("env") or cell["train"])["simulator"]
        if simulator != "batched":
            continue
        key = (cell["experiment"], cell["policy"], cell["seed"])
        found[key] = {
            "experiment": cell["experiment"],
            "policy": cell["policy"],
            "algo": cell["algo"],
            "seed": cell["seed"],
            "folder": None if cell["train_key"] is None else str(batch / "policies" / cell["train_key"]),
            "baseline": evaluation.get("baseline"),
        }
    return list(found.values())


def drive(entry: dict, episodes: int, seed: int) -> dict:
    from navtactic.highway.evaluation import evaluate, incident_counts, policy_task
    from navtactic.registry import learner, load_policy

    if entry["folder"] is None:
        base = entry["baseline"]
        make = learner("highway", entry["algo"]).make
        assert make is not None  # a highway baseline is a driver made afresh
        policy, scenario, overrides = make(), base["scenario"], base["overrides"]
    else:
        policy, sidecar = load_policy(Path(entry["folder"]), "highway")
        scenario, overrides = policy_task(sidecar, None)
    started = time.perf_counter()
    rows, _ = evaluate(scenario, policy, episodes=episodes, seed=seed, overrides=overrides, simulator="batched")
    return {
        "experiment": entry["experiment"],
        "policy": entry["policy"],
        "seed": entry["seed"],
        "scenario": scenario,
        "overrides": overrides,
        **incident_counts(rows),
        "seconds": round(time.perf_counter() - started, 1),
    }


def episode_counts(entries: list[dict], episodes: int, split: bool) -> list[int]:
    """Each entry's episodes: ``episodes`` each, or with ``split`` ``episodes`` for each policy, shared evenly
    (rounded up) among its training seeds."""
    if not split:
        return [episodes] * len(entries)
    seeds: dict[tuple, int] = {}
    for e in entries:
        seeds[(e["experiment"], e["policy"])] = seeds.get((e["experiment"], e["policy"]), 0) + 1
    return [-(-episodes // seeds[(e["experiment"], e["policy"])]) for e in entries]


def _drive_one(job: tuple[dict, int, int]) -> dict:
    import torch

    torch.set_num_threads(1)  # one core a policy: a batch of observations a step is small
    entry, episodes, seed = job
    what = f"{entry['experiment']}/{entry['policy']}" + ("" if entry["seed"] is None else f" seed {entry['seed']}")
    r = drive(entry, episodes, seed)
    print(f"{what}: {incidents(r)} incidents in {r['km']:,.0f} km ({r['seconds']:.0f} s)", flush=True)
    return r


def merge_rows(before: dict, rows: list[dict]) -> list[dict]:
    """The rows of an earlier report's JSON ``before`` whose policy and seed ``rows`` do not measure again (each
    tagged with the command that measured it), then ``rows``."""
    new = {(r["experiment"], r["policy"], r["seed"]) for r in rows}
    kept = [
        {"command": before.get("command"), "split_seeds": bool(before.get("split_seeds")), **r}
        for r in before["rows"]
        if (r["experiment"], r["policy"], r["seed"]) not in new
    ]
    return kept + rows


def measure(args) -> dict:
    entries = [
        e for e in batch_policies(Path(args.batch), args.experiment) if not args.policy or e["policy"] in args.policy
    ]
    if not entries:
        raise SystemExit(f"{args.batch} holds no highway policy evaluated on the batched simulator.")
    counts = episode_counts(entries, args.episodes, args.split_seeds)
    jobs = [(e, n, args.seed) for e, n in zip(entries, counts, strict=True)]
    print(f"{len(jobs)} policies, {sum(counts):,} episodes, {args.workers} at a time ...", flush=True)
    if args.workers > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(args.workers) as pool:
            rows = pool.map(_drive_one, jobs, chunksize=1)
    else:
        rows = [_drive_one(j) for j in jobs]
    command = " ".join(["python", "benchmarks/safety_at_scale.py", *sys.argv[1:]])
    for r in rows:
        r.update(command=command, split_seeds=bool(args.split_seeds))
    if args.add:  # the rows measured before, of the policies not driven now, stay
        path = Path("results") / f"{args.stem}.json"
        rows = merge_rows(json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {"rows": []}, rows)
    return {
        "commands": list(dict.fromkeys(r["command"] for r in rows)),
        "seed": args.seed,
        "rows": rows,
        "environment": run_environment(),
    }


def _rate(count: int, km: float) -> str:
    rate, low, high = per_1000_km(count, km)
    return f"{rate:.2f} [{low:.2f}, {high:.2f}]"


def report(d: dict, stem: str = STEM) -> str:
    env = d["environment"]
    commands = d.get("commands") or [d["command"]]
    by = " and then ".join(f"`{c}`" for c in commands)
    kinds = " | ".join(f"{name} | per 1,000 km" for _, name in INCIDENTS)
    lines = [
        "# Safety at scale: incidents per 1,000 km on the batched simulator",
        "",
        f"Measured by {by}; every figure below is computed from `results/{stem}.json`, which "
        f"{'they' if len(commands) > 1 else 'it'} wrote. Machine: {env['cpus']} CPUs, Python {env['python']}, "
        f"load average {env['loadavg_1min_end']} at the end.",
        "",
        "Each policy drove the episodes of its row on the batched simulator, from the same evaluation seeds (block "
        f"{d['seed']}; a training seed's share of a policy's episodes, with --split-seeds, the first of them). "
        "An incident is an episode that ends in a collision, off the road without a collision, or (on a corridor) "
        "in a lane that does not go on along the route, each read from the simulator's state; the rates are per "
        "1,000 km of forward progress, with Garwood's exact 95% Poisson interval; a learner's pooled row sums its "
        "seeds' counts and kilometres.",
        "",
    ]
    groups: dict[tuple, list[dict]] = {}
    for r in d["rows"]:
        groups.setdefault((r["experiment"], r["policy"]), []).append(r)
    totals = {g: pool_counts(rows) for g, rows in groups.items()}
    ranked = sorted(totals.items(), key=lambda kv: incidents(kv[1]) / kv[1]["km"])
    base = next((t for (_, policy), t in totals.items() if policy == "idm"), None)
    lines += [
        "## Ranked by incidents per 1,000 km",
        "",
        "Each policy's seeds pooled; the ratio is its incident rate over IDM+MOBIL's"
        + ("" if base is not None and incidents(base) else " (none here: no IDM+MOBIL row with an incident)")
        + ".",
        "",
        "| rank | policy | seeds | km | incidents per 1,000 km [95%] | times IDM+MOBIL's | mean speed m/s |",
        "|---|---|---|---|---|---|---|",
    ]
    for rank, ((experiment, policy), t) in enumerate(ranked, 1):
        ratio = (
            "—" if not base or not incidents(base) else f"{incidents(t) / t['km'] * base['km'] / incidents(base):.2f}"
        )
        seeds = sum(r["seed"] is not None for r in groups[(experiment, policy)]) or "—"
        lines.append(
            f"| {rank} | {experiment}/{policy} | {seeds} | {t['km']:,.0f} | {_rate(incidents(t), t['km'])} | "
            f"{ratio} | {t['mean_speed']:.2f} |"
        )
    learned = [(g, t) for g, t in ranked if g[1] != "idm"]
    if base is not None and learned:
        (experiment, policy), best = learned[0]
        high = per_1000_km(incidents(best), best["km"])[2]
        rate = 1000.0 * incidents(base) / base["km"]
        lines += [
            "",
            f"The learner with the fewest incidents per 1,000 km is {experiment}/{policy}; the upper end of its "
            f"interval, {high:.2f}, is {'at or below' if high <= rate else 'above'} IDM+MOBIL's {rate:.2f} (an "
            '"at most IDM+MOBIL\'s" goal is judged on that upper end).',
        ]
    counted = [(g, t) for g, t in ranked if "collision_kinds" in t]
    if counted:
        from navtactic.highway.behaviour import COLLISION_KINDS

        lines += [
            "",
            "## Who hit whom",
            "",
            "Each collision by where the other stood when they touched, from the road's state at the crash "
            "(navtactic.highway.behaviour.collision_kind): the ego ran into the car ahead in its lane (rear-end), a "
            "car behind ran into the ego (rear-ended), side to side in a lane change of the ego's or of the other's, "
            "or into a road object; counts, and per 1,000 km.",
            "",
            "| policy | km | collisions | " + " | ".join(COLLISION_KINDS) + " |",
            "|---|---|---|" + "---|" * len(COLLISION_KINDS),
        ]
        for (experiment, policy), t in counted:
            cells = [
                f"{t['collision_kinds'].get(k, 0)} ({per_1000_km(t['collision_kinds'].get(k, 0), t['km'])[0]:.2f})"
                for k in COLLISION_KINDS
            ]
            lines.append(f"| {experiment}/{policy} | {t['km']:,.0f} | {t['collisions']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Every row",
        "",
        f"| policy | seed | episodes | km | incidents | per 1,000 km [95%] | {kinds} | mean speed m/s |",
        "|---|---|---|---|---|---|" + "---|---|" * len(INCIDENTS) + "---|",
    ]

    def line(label: str, seed: str, r: dict) -> str:
        counts = " | ".join(f"{r[key]} | {_rate(r[key], r['km'])}" for key, _ in INCIDENTS)
        return (
            f"| {label} | {seed} | {r['episodes']:,} | {r['km']:,.0f} | {incidents(r)} | "
            f"{_rate(incidents(r), r['km'])} | {counts} | {r['mean_speed']:.2f} |"
        )

    for (experiment, policy), rows in groups.items():
        for r in rows:
            lines.append(line(f"{experiment}/{policy}", "—" if r["seed"] is None else str(r["seed"]), r))
        if len(rows) > 1:
            lines.append(
                line(f"**{experiment}/{policy}, {len(rows)} seeds pooled**", "—", totals[(experiment, policy)])
            )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", default="runs/tactical-residual", help="a `navtactic run` results folder")
    parser.add_argument("--experiment", action="append", help="only this experiment of the run (repeatable)")
    parser.add_argument("--policy", action="append", help="only this policy of the run (repeatable)")
    parser.add_argument("--episodes", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0, help="the block of evaluation seeds")
    parser.add_argument(
        "--split-seeds", action="store_true", help="--episodes for each policy, shared among its training seeds"
    )
    parser.add_argument("--workers", type=int, default=1, help="policies driven at once, one process each")
    parser.add_argument("--stem", default=STEM, help="the name of the report and its JSON in results/")
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument(
        "--add", action="store_true", help="keep the rows the report's JSON holds of policies not driven now"
    )
    args = parser.parse_args()
    path = measured_report(
        Path("results"), args.stem, lambda: measure(args), lambda d: report(d, args.stem), args.report_only
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
