"""A typical and the worst evaluation episode of a highway policy as animated GIFs, so a reader sees what it does.

Run from the project root:

    python benchmarks/policy_gifs.py POLICY_DIR --name ppo-residual-s0 --episodes 1000
    python benchmarks/policy_gifs.py --baseline idm --env highway-fast --name idm --episodes 1000

The policy drives ``--episodes`` evaluation episodes on the batched simulator (the seeds every policy gets);
the typical one is the episode whose mean forward speed is the median's, among those without a collision; the
worst is its first collision, or else its slowest episode. Both are driven again on stock highway-env and drawn
there, into results/gifs/NAME-typical.gif and NAME-worst.gif, and their rows (with the lane changes, overtakes
and headways) into results/gifs/NAME.json.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import numpy as np

from navtactic.artifacts import atomic_write_json


def main() -> None:
    from navtactic.cli.tactical import tactical_policy
    from navtactic.highway.evaluation import evaluate, write_gif

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", nargs="?", type=Path)
    parser.add_argument("--baseline")
    parser.add_argument("--env")
    parser.add_argument("--name", required=True)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--out", type=Path, default=Path("results/gifs"))
    args = parser.parse_args()
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    label, policy, scenario, overrides = tactical_policy(args.model, args.baseline, args.env)
    rows, _ = evaluate(scenario, policy, episodes=args.episodes, overrides=overrides, simulator="batched")
    clean = [i for i, r in enumerate(rows) if not r.collision] or list(range(len(rows)))
    median = float(np.median([rows[i].mean_speed for i in clean]))
    typical = min(clean, key=lambda i: abs(rows[i].mean_speed - median))
    crashes = [i for i, r in enumerate(rows) if r.collision]
    worst = crashes[0] if crashes else min(range(len(rows)), key=lambda i: rows[i].mean_speed)
    args.out.mkdir(parents=True, exist_ok=True)
    picked = {}
    for kind, index in (("typical", typical), ("worst", worst)):
        path = args.out / f"{args.name}-{kind}.gif"
        write_gif(scenario, policy, path, episodes=args.episodes, overrides=overrides, index=index)
        picked[kind] = {"episode": index, "gif": path.name, **rows[index].to_dict()}
        print(f"{kind}: episode {index} -> {path}")
    atomic_write_json(
        args.out / f"{args.name}.json",
        {"policy": label, "scenario": scenario, "overrides": overrides, "episodes": args.episodes, **picked},
    )
    print(json.dumps(picked, indent=1))


if __name__ == "__main__":
    main()
