"""Can NEAT's starting network imitate IDM+MOBIL? A probe before seeding a population by imitation.

Run from the project root:

    python benchmarks/neat_imitation_probe.py            # writes results/neat-imitation-probe.md and .json
    python benchmarks/neat_imitation_probe.py --report-only

A highway NEAT genome starts as neat.cfg makes it: every one of the 63 inputs (the Kinematics observation,
flattened; among its features the offset from the lane's centre) linked straight to the two outputs, no hidden
node, ``tanh(2.5 z)`` outputs. So the best start a population could be seeded with is the network of that shape
closest to IDM+MOBIL's actions. This probe fits it by ridge regression of ``atanh(action) / 2.5`` on the
observation, over states that IDM+MOBIL drives into on the batched simulator (``--roads`` roads, one 30 s episode
each), then over more states that the fitted network drives into, labelled with IDM+MOBIL's action there (DAgger,
Ross et al. 2011: each round the network drives a share ``1 - 0.5^round`` of the decisions). After each fit the
network drives ``--episodes`` evaluation episodes (the seeds every policy gets) and its collision and off-road
rates and forward speed are recorded, beside IDM+MOBIL's on the same episodes. Every figure in the report comes
from the JSON this command wrote.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from navtactic.artifacts import measured_report, run_environment

STEM = "neat-imitation-probe"
SCENARIO = "highway-fast"
TRAIN_SEED = 3_000_000  # training states' seeds, apart from the evaluation seeds


def collect(weights: np.ndarray | None, roads: int, seed: int, share: float) -> tuple[np.ndarray, np.ndarray]:
    """Observations and IDM+MOBIL's actions on ``roads`` roads for one episode, the fitted network driving a
    ``share`` of the decisions (none without ``weights``)."""
    from navtactic.highway.sim.simulator import BatchedHighway

    sim = BatchedHighway(SCENARIO, roads, {})
    obs = sim.reset(seed=list(range(seed, seed + roads)))
    rng = np.random.default_rng(seed)
    everyone = np.ones(roads, dtype=np.bool_)
    xs, ys = [], []
    for _ in range(int(round(sim.spec.duration * sim.spec.policy_frequency))):
        expert = sim.idm_actions(everyone)
        flat = obs.reshape(roads, -1)
        xs.append(flat.copy())
        ys.append(expert.copy())
        action = expert
        if weights is not None:
            mine = network(weights, flat)
            action = np.where((rng.random(roads) < share)[:, None], mine, expert)
        obs, *_ = sim.step(action)
    return np.concatenate(xs), np.concatenate(ys)


def network(weights: np.ndarray, flat: np.ndarray) -> np.ndarray:
    return np.clip(np.tanh(2.5 * (flat @ weights[:-1] + weights[-1])), -1, 1).astype(np.float32)


def fit(x: np.ndarray, y: np.ndarray, ridge: float) -> np.ndarray:
    """Input weights and biases (64 x 2) within neat.cfg's weight bounds [-4, 4]."""
    a = np.hstack([x, np.ones((len(x), 1))])
    target = np.arctanh(np.clip(y, -0.95, 0.95)) / 2.5
    return np.clip(np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ target), -4.0, 4.0)


def drive(act, episodes: int) -> dict:
    from navtactic.highway.evaluation import episode_seeds
    from navtactic.highway.sim.vector import run_episodes

    rows = run_episodes(SCENARIO, act, episode_seeds(episodes))
    return {
        "collision_rate": float(np.mean([r.collision for r in rows])),
        "offroad_rate": float(np.mean([r.offroad for r in rows])),
        "mean_speed": float(np.mean([r.mean_speed for r in rows])),
    }


def measure(args) -> dict:
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    start = time.perf_counter()
    x, y = collect(None, args.roads, TRAIN_SEED, 0.0)
    half = len(x) // 2
    order = np.random.default_rng(0).permutation(len(x))
    train, held = order[:half], order[half:]
    w = fit(x[train], y[train], args.ridge)
    err = ((network(w, x[held]) - y[held]) ** 2).mean(axis=0)
    r2 = [float(v) for v in 1 - err / y[held].var(axis=0)]
    rounds = []
    w = fit(x, y, args.ridge)
    for r in range(args.rounds + 1):
        if r > 0:
            more = collect(w, args.roads, TRAIN_SEED + 10_000 * r, 1 - 0.5**r)
            x, y = np.vstack([x, more[0]]), np.vstack([y, more[1]])
            w = fit(x, y, args.ridge)
        figures = drive(lambda obs, which, w=w: network(w, obs.reshape(len(obs), -1)), args.episodes)
        rounds.append({"round": r, "states": int(len(x)), **figures})
        print(f"round {r}: {len(x)} states, {figures}", file=sys.stderr, flush=True)
    return {
        "command": "python benchmarks/neat_imitation_probe.py " + " ".join(sys.argv[1:]),
        "scenario": SCENARIO,
        "roads": args.roads,
        "episodes": args.episodes,
        "ridge": args.ridge,
        "held_out_r2": {"acceleration": r2[0], "steering": r2[1]},
        "idm": idm_figures(args.episodes),
        "rounds": rounds,
        "seconds": round(time.perf_counter() - start, 1),
        "environment": run_environment(),
    }


def idm_figures(episodes: int) -> dict:
    from navtactic.highway.drivers import IDMDriver
    from navtactic.highway.evaluation import evaluate

    rows, _ = evaluate(SCENARIO, IDMDriver(), episodes=episodes, simulator="batched")
    return {
        "collision_rate": float(np.mean([r.collision for r in rows])),
        "offroad_rate": float(np.mean([r.offroad for r in rows])),
        "mean_speed": float(np.mean([r.mean_speed for r in rows])),
    }


def report(d: dict) -> str:
    def pct(v: float) -> str:
        return f"{100 * v:.1f}%"

    i = d["idm"]
    lines = [
        "# Can NEAT's starting network imitate IDM+MOBIL?",
        "",
        f"Measured by `{d['command'].strip()}` in {d['seconds']} s; every figure below is computed from "
        f"`results/{STEM}.json`, which it wrote. Machine: {d['environment']['cpus']} CPUs, Python "
        f"{d['environment']['python']}.",
        "",
        f"The network of a highway NEAT genome's starting shape (63 inputs linked straight to 2 `tanh(2.5 z)` "
        f"outputs) fitted to IDM+MOBIL's actions by ridge regression (λ = {d['ridge']}), on {d['scenario']}, "
        f"states of {d['roads']} roads an episode; round 0 on IDM+MOBIL's own drives, each later round adding the "
        f"states the fitted network drives into (DAgger). Held-out R² of round 0's fit: acceleration "
        f"{d['held_out_r2']['acceleration']:.2f}, steering {d['held_out_r2']['steering']:.2f}.",
        "",
        f"Each fit drives the first {d['episodes']:,} evaluation episodes on the batched simulator.",
        "",
        "| driver | states fitted | collisions | off the road | forward speed |",
        "|---|---|---|---|---|",
        f"| IDM+MOBIL | — | {pct(i['collision_rate'])} | {pct(i['offroad_rate'])} | {i['mean_speed']:.2f} m/s |",
    ]
    for r in d["rounds"]:
        lines.append(
            f"| linear imitation, round {r['round']} | {r['states']:,} | {pct(r['collision_rate'])} | "
            f"{pct(r['offroad_rate'])} | {r['mean_speed']:.2f} m/s |"
        )
    near = [
        r
        for r in d["rounds"]
        if r["offroad_rate"] + r["collision_rate"] <= i["offroad_rate"] + i["collision_rate"] + 0.05
    ]
    best = min(d["rounds"], key=lambda r: (r["offroad_rate"] + r["collision_rate"], -r["mean_speed"]))
    if near:
        verdict = (
            f"Round {near[0]['round']} drives within 5 points of IDM+MOBIL's failures, at "
            f"{near[0]['mean_speed']:.2f} m/s: a population can be seeded with it."
        )
    else:
        verdict = (
            f"No round drives like IDM+MOBIL: the one with the fewest failures (round {best['round']}) collides in "
            f"{pct(best['collision_rate'])} and leaves the road in {pct(best['offroad_rate'])} of the episodes, at "
            f"{best['mean_speed']:.2f} m/s. The observation holds the ego's offset from its lane's centre, so "
            "keeping a lane is within a linear network's reach; what it most likely cannot draw are IDM+MOBIL's "
            "switches (a lane change flips the offset's sign halfway, a car ahead turns free driving into "
            "braking), which a network without hidden nodes can only average. Seeding by imitation would need "
            "hidden nodes in the seed genomes (not tried here)."
        )
    lines += ["", verdict, ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--roads", type=int, default=256)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--ridge", type=float, default=1e-2)
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    print(f"wrote {measured_report(args.results, STEM, lambda: measure(args), report, args.report_only)}")


if __name__ == "__main__":
    main()
