"""Which hidden ReLU units of the trained dqn-thesis networks still fire on the test grids.

Reads the policies that `navtactic run scenarios/thesis-dqn.toml --out runs/thesis-dqn` trained (Table 4.4's
gradient-descent cells) and prints, per learning rate and seed, the share of each hidden layer's units that
fire on at least one of the 2,500 test grids' start states, and the mean share that fires on a grid:

    python benchmarks/thesis_dqn_units.py [--runs runs/thesis-dqn]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from navtactic.grid.world import GridWorld
from navtactic.registry import load_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=Path("runs/thesis-dqn"))
    args = ap.parse_args()
    world = GridWorld()
    _, test = world.split(7500, 2500, 0)
    x = torch.from_numpy(world.observe(test, world.player[test]))
    rows = []
    for folder in sorted((args.runs / "policies").iterdir()):
        train = json.loads((folder / "batch-train.json").read_text(encoding="utf-8"))["train"]
        options = train["options"]
        if train["algo"] != "dqn-thesis" or "optimizer" in options:
            continue
        policy, _ = load_policy(folder)
        fired, h = [], x
        with torch.no_grad():
            for layer in policy.net.layers:
                h = layer(h)
                if isinstance(layer, torch.nn.ReLU):
                    on = (h > 0).float()
                    fired.append((on.max(0).values.mean().item(), on.mean().item()))
        rows.append((options.get("lr", 0.01), train["seed"], fired))
    print(
        "| alpha | seed | H1: units that ever fire | H1: firing a grid | H2: units that ever fire | H2: firing a grid |"
    )
    print("|---|---|---|---|---|---|")
    for lr, seed, fired in sorted(rows, key=lambda r: (-r[0], r[1])):
        print(f"| {lr:g} | {seed} | " + " | ".join(f"{100 * a:.1f}% | {100 * b:.1f}%" for a, b in fired) + " |")


if __name__ == "__main__":
    main()
