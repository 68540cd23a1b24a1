"""Benchmark of the grid DQN learners against the thesis; writes results/grid-dqn.md and .json.

Run from the project root (resumable: finished runs with the same resolved config are read back
from their policy folders):

    python benchmarks/grid_dqn.py                     # 10 dqn-thesis seeds, 3 dqn seeds, readings, ablations
    python benchmarks/grid_dqn.py --thesis-seeds 0    # only the fast learner
    python benchmarks/grid_dqn.py --report-only       # rebuild the .md from results/grid-dqn.json

Every figure in the report comes from the JSON this command writes; the thesis's figures are quoted
from navtactic.grid.thesis and named as the thesis's.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

import numpy as np
import torch

from navtactic.artifacts import atomic_write, atomic_write_json, atomic_write_text
from navtactic.grid import thesis
from navtactic.grid.bench import step_throughput
from navtactic.grid.dqn import FAST_DEFAULTS, THESIS_DEFAULTS
from navtactic.grid.job import GridTrainJob, first_reached, read_curve_csv, train_grid_policy
from navtactic.grid.metrics import format_rate, rollout
from navtactic.grid.world import GridWorld
from navtactic.learn.policy import load_policy
from navtactic.stats import format_mean_std

READINGS = [
    ("lr 0.001", {"lr": 0.001}),
    ("lr 0.04", {"lr": 0.04}),
    ("lr 0.1", {"lr": 0.1}),
    ("ε falls per move (step 10 read literally)", {"epsilon_decay": "step"}),
    ("SGD with momentum 0.9", {"optimizer": "momentum"}),
    ("γ = 0.5", {"gamma": 0.5}),
    ("γ = 0 (immediate rewards only)", {"gamma": 0.0}),
    ("torch's default initialisation", {"init": "torch"}),
    ("training grids in enumeration order", {"order": "enumeration"}),
]
"""Other readings of the thesis's text for dqn-thesis, each on seed 0 (`--set KEY=VALUE`)."""
ADAM = {"optimizer": "adam", "lr": 0.001}
ABLATIONS = [
    ("flat-view", {"view": "flat"}),
    ("uniform-replay", {"priority_alpha": 0}),
    ("half-the-updates", {"updates": 4000}),
    ("big-batches", {"batch": 2048, "updates": 2000, "target_every": 50, "eval_every": 100}),
]


def run(algo: str, seed: int, root: Path, options: dict) -> dict:
    """Train (or read back) one run; its figures, its load and the seconds to the thesis's final level."""
    out = root / f"{algo}-seed{seed}"
    sidecar = out / "policy.json"
    defaults = FAST_DEFAULTS if algo == "dqn" else THESIS_DEFAULTS
    data = json.loads(sidecar.read_text()) if sidecar.is_file() else None
    if data is not None and data.get("config") == json.loads(json.dumps({**defaults, **options})):
        print(f"{algo} seed {seed}: reusing {out}", flush=True)
    else:
        print(f"{algo} seed {seed}: training ...", flush=True)
        s = train_grid_policy(GridTrainJob(algo=algo, seed=seed, out=out, options=dict(options), progress=False))
        print(f"  {s['train_seconds']:.1f} s, test {format_rate(s['metrics']['test']['solved_rate'])}, "
              f"all {format_rate(s['metrics']['all']['solved_rate'])}", flush=True)
        data = json.loads(sidecar.read_text())
        data["info"]["loadavg_1min_end"] = round(os.getloadavg()[0], 2)
        atomic_write_json(sidecar, data)
    reached = first_reached(read_curve_csv(out / "curve.csv"), thesis.DQN_FINAL["test"])
    return {"seed": seed, "out": str(out), "train_seconds": data["train_seconds"], "metrics": data["metrics"],
            **data["info"], "seconds_to_thesis_level": None if reached is None else reached["seconds"]}


@torch.no_grad()
def collapse(folder: Path, world: GridWorld, test: np.ndarray) -> dict:
    """What a dqn-thesis network answers on the test grids: its Q-values and how many grids share one move."""
    policy, _ = load_policy(folder)
    q = policy.q_values(world.observe(test, world.player[test]))
    moves = q.argmax(axis=1)
    return {"q_mean": float(q.mean()), "q_std_across_grids": float(q.std(axis=0).mean()),
            "most_common_move_share": float(np.bincount(moves, minlength=4).max() / len(moves))}


def unsolved_astar_steps(folder: Path, world: GridWorld) -> dict[str, int]:
    """A*'s step counts of the grids a policy leaves unsolved among all grids (count per step count)."""
    policy, _ = load_policy(folder)
    solved, _ = rollout(world, np.arange(len(world)), policy.act)
    steps = world.optimal_steps()[~solved]
    return {str(k): int(v) for k, v in zip(*np.unique(steps, return_counts=True), strict=True)}


def measure(args) -> dict:
    load_before = os.getloadavg()
    thesis_runs = [run("dqn-thesis", s, args.runs, {}) for s in range(args.thesis_seeds)]
    adam = [run("dqn-thesis", s, args.runs / "adam", ADAM) for s in range(min(3, args.thesis_seeds))]
    readings = [{"name": name, "options": opts, **run("dqn-thesis", 0, args.runs / f"reading-{i}", opts)}
                for i, (name, opts) in enumerate(READINGS if args.readings and args.thesis_seeds else [])]
    fast = [run("dqn", s, args.runs, {}) for s in range(args.dqn_seeds)]
    ablation = [{"name": name, "options": opts, **run("dqn", 0, args.runs / f"ablation-{name}", opts)}
                for name, opts in (ABLATIONS if args.ablation else [])]
    world = GridWorld()
    _, test = world.split(7500, 2500, 0)
    diagnosis = {}
    if thesis_runs:
        diagnosis["dqn_thesis_seed0"] = collapse(Path(thesis_runs[0]["out"]), world, test)
    if fast:
        diagnosis["dqn_seed0_unsolved_astar_steps"] = unsolved_astar_steps(Path(fast[0]["out"]), world)
    tp = step_throughput(seconds=3.0, batch=4096)
    load_after = os.getloadavg()
    env = {"cpus": os.cpu_count(), "python": platform.python_version(), "machine": platform.machine(),
           "loadavg_1min_before": round(load_before[0], 2), "loadavg_1min_after": round(load_after[0], 2)}
    return {"thesis": {"dqn_default": thesis.DQN_DEFAULT, "dqn_final": thesis.DQN_FINAL,
                       "unsolved_in_training": thesis.DQN_UNSOLVED_IN_TRAINING, "adam": thesis.DQN_ADAM},
            "dqn_thesis": thesis_runs, "dqn_thesis_adam": adam, "readings": readings, "dqn": fast,
            "ablation": ablation, "diagnosis": diagnosis, "throughput": tp, "environment": env,
            "command": " ".join(["python", "benchmarks/grid_dqn.py", *sys.argv[1:]])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--thesis-seeds", type=int, default=10)
    ap.add_argument("--dqn-seeds", type=int, default=3)
    ap.add_argument("--runs", type=Path, default=Path("runs/bench-grid-dqn"))
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--no-ablation", dest="ablation", action="store_false", help="skip the dqn variants on seed 0")
    ap.add_argument("--no-readings", dest="readings", action="store_false",
                    help="skip the other readings of the thesis for dqn-thesis")
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    json_path = args.results / "grid-dqn.json"
    if args.report_only:
        data = json.loads(json_path.read_text())
    else:
        data = measure(args)
        atomic_write_json(json_path, data)
        figures = args.results / "grid-dqn"
        for name, folder in (("dqn-thesis", args.runs / "dqn-thesis-seed0"),
                             ("dqn-thesis-adam", args.runs / "adam" / "dqn-thesis-seed0"),
                             ("dqn", args.runs / "dqn-seed0")):
            if (folder / "training.png").is_file():
                png = (folder / "training.png").read_bytes()
                atomic_write(figures / f"{name}-training.png", lambda p, png=png: p.write_bytes(png))
    atomic_write_text(args.results / "grid-dqn.md", report(data))
    print(f"wrote {args.results / 'grid-dqn.md'}")


def rates(runs: list[dict], split: str, key: str = "solved_rate") -> list[float]:
    return [r["metrics"][split][key] for r in runs]


def set_flags(options: dict) -> str:
    """The options as the --set flags that give them, in a fixed order."""
    return " ".join(f"--set {k}={json.dumps(v).replace(' ', '')}" for k, v in sorted(options.items()))


def loads(runs: list[dict]) -> str:
    values = [r["loadavg_1min_end"] for r in runs if "loadavg_1min_end" in r]
    if not values:
        return "not recorded"
    return f"{min(values)}" if min(values) == max(values) else f"{min(values)}-{max(values)}"


def report(d: dict) -> str:
    t, env = d["thesis"], d["environment"]
    default, final = t["dqn_default"], t["dqn_final"]
    lines = ["# Grid task: deep Q-learning against the thesis", "",
             f"Measured by `{d.get('command', 'python benchmarks/grid_dqn.py')}`; every figure below is computed "
             "from `results/grid-dqn.json`, which that command wrote, except those named as the thesis's.", "",
             f"Machine: {env['cpus']} CPUs, Python {env['python']}; 1-minute load average "
             f"{env['loadavg_1min_before']} before and {env['loadavg_1min_after']} after the last invocation "
             "(2.0 means both cores busy, which slows every timing below). The command is resumable: runs "
             "that had finished are read back from their folders, each with the load average at its own end.", ""]
    if d["dqn_thesis"]:
        r = d["dqn_thesis"]
        lines += ["## Faithfulness: `dqn-thesis`, the thesis's default configuration, one epoch of 7,500 grids", "",
                  "| | navtactic | thesis (4.1.1) |", "|---|---|---|",
                  f"| runs | {len(r)} seeds | {default['runs']} runs |",
                  f"| result value on the 2,500 test grids | {format_mean_std(rates(r, 'test'))} | "
                  f"{100 * default['mean']:.2f}% ± {100 * default['std']:.2f} |",
                  f"| seconds per run | {np.mean([x['train_seconds'] for x in r]):.1f} (load {loads(r)}) | "
                  f"{default['seconds']} |",
                  f"| unsolved grids in training (mean) | {np.mean([x['unsolved_in_training'] for x in r]):,.0f} | "
                  f"{t['unsolved_in_training']:,} (Table 4.11) |", ""]
        if d["dqn_thesis_adam"]:
            a = d["dqn_thesis_adam"]
            lines += [f"Same algorithm with Adam (lr {ADAM['lr']}) instead of SGD, {len(a)} seeds: result value "
                      f"{format_mean_std(rates(a, 'test'))} on the test grids (thesis Table 4.3, tiny-dnn's adam: "
                      f"{100 * t['adam']:.2f}%).", ""]
        if d.get("readings"):
            lines += ["Other readings of the thesis's text (seed 0, all 7,500 training grids, one epoch; each row is "
                      "`navtactic grid train --algo dqn-thesis --seed 0 --out DIR` plus the options shown):", "",
                      "| reading | options | test result value |", "|---|---|---|",
                      f"| as written (above) | | {format_rate(d['dqn_thesis'][0]['metrics']['test']['solved_rate'])} |"]
            for x in d["readings"]:
                opts = set_flags(x["options"])
                lines.append(f"| {x['name']} | `{opts}` | {format_rate(x['metrics']['test']['solved_rate'])} |")
            lines.append("")
    if d["dqn"]:
        f = d["dqn"]
        lines += ["## `dqn`: our fast learner", "",
                  "Goal: result value ≥ 99.9% and optimal steps ≥ 99.9% over all 43,472 grids, trained in ≤ 60 s. "
                  f"Thesis final run {final['run']} (Table 4.13): {100 * final['test']:.2f}% of the 2,500 test grids, "
                  f"{100 * final['optimal']:.2f}% optimal, after {final['time']}.", "",
                  "| seed | train s | load at end | all: result value | all: optimal steps | test: result value | "
                  f"test: optimal | s to {100 * final['test']:.2f}% on test |", "|---|---|---|---|---|---|---|---|"]
        for r in f:
            m = r["metrics"]
            first = r.get("seconds_to_thesis_level")
            lines.append(f"| {r['seed']} | {r['train_seconds']:.1f} | {r.get('loadavg_1min_end', '—')} | "
                         f"{format_rate(m['all']['solved_rate'])} | {format_rate(m['all']['optimal_rate'])} | "
                         f"{format_rate(m['test']['solved_rate'])} | {format_rate(m['test']['optimal_rate'])} | "
                         f"{'—' if first is None else f'{first:.1f}'} |")
        lines += ["", f"Mean over {len(f)} seeds: all grids {format_mean_std(rates(f, 'all'))}, "
                  f"optimal {format_mean_std(rates(f, 'all', 'optimal_rate'))}, "
                  f"{np.mean([r['train_seconds'] for r in f]):.1f} s of training.", ""]
        m = f[0]["metrics"]
        lines += ["Table 4.13 layout, seed 0:", "", "| | train | test | all |", "|---|---|---|---|"]
        for label, key, fmt in (("Grids", "grids", "{:,}".format), ("Unsolved grids", "unsolved", "{:,}".format),
                                ("Result value", "solved_rate", format_rate),
                                ("Times more steps", "times_more_steps", "{:,}".format),
                                ("Difference steps", "difference_steps", "{:,}".format),
                                ("Optimal steps", "optimal_rate", format_rate)):
            lines.append(f"| {label} | " + " | ".join(fmt(m[s][key]) for s in ("train", "test", "all")) + " |")
        lines.append("")
    if d.get("ablation"):
        lines += ["What each part of `dqn` is worth, and what more capacity or time buys (seed 0, same split; "
                  "each row is `navtactic grid train --algo dqn --seed 0 --out DIR` plus the options shown):", "",
                  "| variant | options | train s | all: result value | all: optimal steps | test: result value |",
                  "|---|---|---|---|---|---|"]
        for name, r in ([("default", d["dqn"][0])] if d["dqn"] else []) + [(x["name"], x) for x in d["ablation"]]:
            m = r["metrics"]
            opts = set_flags(r.get("options", {}))
            lines.append(f"| {name} | {f'`{opts}`' if opts else ''} | {r['train_seconds']:.1f} | "
                         f"{format_rate(m['all']['solved_rate'])} | {format_rate(m['all']['optimal_rate'])} | "
                         f"{format_rate(m['test']['solved_rate'])} |")
        lines.append("")
    lines += ["Training curves of seed 0 (result value on the test grids, and the loss): "
              "`results/grid-dqn/dqn-training.png`, `dqn-thesis-training.png`, `dqn-thesis-adam-training.png`.", ""]
    lines += explanation(d)
    tp = d["throughput"]
    lines += ["## Throughput (same run)", "",
              f"Random-action environment steps per second: batched world ({tp['batch']} grids at once) "
              f"{tp['batched_steps_per_s']:,.0f}, Gymnasium env {tp['gym_steps_per_s']:,.0f}: "
              f"**{tp['ratio']:.0f}x**. Rerun alone with `navtactic bench grid --json`.", ""]
    return "\n".join(lines)


def explanation(d: dict) -> list[str]:
    """The reading of the figures; its numbers come from the JSON (the diagnosis of the saved policies)."""
    diag, default = d.get("diagnosis", {}), d["thesis"]["dqn_default"]
    out = ["## Reading the figures", "",
           "**Superseded for `dqn-thesis`.** These `dqn-thesis` runs read the wall layer with the 20 border cells "
           "(now `--set border=true`). With the thesis's encoding, the wall item alone (`dqn-thesis`'s default "
           "since), the same loop reaches 81.56% ± 4.13 over 10 seeds (thesis 83.76% ± 2.77): "
           "`results/thesis-dqn.md`.", ""]
    if d["dqn_thesis"] and "dqn_thesis_seed0" in diag:
        c = diag["dqn_thesis_seed0"]
        test = format_mean_std(rates(d["dqn_thesis"], "test"))
        out += [
            f"**Why `dqn-thesis` does not reach the thesis's {100 * default['mean']:.2f}%.** Our `dqn-thesis` is "
            "Algorithm 1 as written: 144-150-200-4 MLP, ReLU, identity output, Xavier-uniform weights and zero "
            "biases (tiny-dnn's defaults), plain SGD with learning rate 0.01 on the mean squared error over the four "
            "outputs (tiny-dnn's `mse`), one SGD step per transition, no replay, no target network, ε from 1.0 down "
            "by 1/7,500 per grid to 0.1, γ = 0.9 (the thesis does not state γ). With torch's SGD it collapses onto a "
            f"pessimistic answer that hardly depends on the grid: seed 0's network gives a mean Q-value of "
            f"{c['q_mean']:.2f} on the test grids, with a spread across grids of only {c['q_std_across_grids']:.2f} "
            f"per action, and plays the same first move on {100 * c['most_common_move_share']:.1f}% of them "
            f"(most early transitions end on a wall at -10, and -1 + 0.9 · Q = Q at Q = -10). The result value, "
            f"{test}, is that of a nearly constant move. None of the other readings of the text in the table above "
            "comes near the thesis, while changing only the optimiser to (PyTorch's) Adam makes the same loop learn. "
            "A reading of tiny-dnn 1.0's source (`results/thesis-dqn.md`) finds its gradient-descent step, called "
            "once per transition, equal to torch's SGD step (the same mse derivative, no batch scaling, gradients "
            "cleared after every update, Xavier weights and zero biases in float32); so the difference is not in "
            "the library's update but in a part of the thesis's program its text does not give. The same reading "
            "explains its Table 4.3: tiny-dnn's `fit` clears the optimiser's state on every call, which makes "
            "momentum plain gradient descent and Adam, RMSprop and adagrad sign-like steps.", ""]
    if d["dqn"] and "dqn_seed0_unsolved_astar_steps" in diag:
        hist = diag["dqn_seed0_unsolved_astar_steps"]
        spread = ", ".join(f"{n} with {k} steps" for k, n in sorted(hist.items(), key=lambda kv: int(kv[0])))
        out += [
            "**What `dqn` is.** Every grid is a state of the task (a move gives the grid with the player on the next "
            "cell), so the replay is the set of grids visited by ε-greedy play on the training grids, each state's "
            "four Q-targets follow from the known dynamics (full backups), and the target network is a table of its "
            f"Q-values over all states, refreshed every {FAST_DEFAULTS['target_every']} updates. The grids seed 0 "
            f"still fails among all 43,472, by A*'s step count: {spread or 'none'}. The ablation table shows what "
            "each part is worth. Next we "
            "would try a value-iteration (convolutional) network over the grid, which represents \"the path around\" "
            "directly, to need fewer updates.", ""]
    return out


if __name__ == "__main__":
    main()
