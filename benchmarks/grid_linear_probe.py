"""How far the NEAT start genome's shape can go: the thesis's 144 inputs linked straight to the 4 ReLU outputs
(576 weights, no hidden neuron), its weights fitted to A*'s moves instead of evolved. Writes
results/grid-linear-probe.md and .json. Run from the project root:

    python benchmarks/grid_linear_probe.py               # about a minute on one core

The weights are fitted on the training grids of the thesis split (split seed 0) only, by softmax regression
on the moves that keep the player on a shortest path (all of them, equally weighted), then the policy plays
the test grids greedily (argmax of the ReLU outputs, at most 10 steps), as every grid learner is evaluated.
The fit is convex: its start (seed 0) does not change the figures to the last digit shown.
The figure bounds from below what evolved weights of the same network could reach; every figure in the
report comes from the JSON beside it, which this command wrote.
"""

from __future__ import annotations

import argparse
import platform
import sys
from pathlib import Path

import numpy as np

from navtactic.artifacts import atomic_write_json, atomic_write_text
from navtactic.errors import NavtacticError
from navtactic.grid.metrics import evaluate, format_rate
from navtactic.grid.world import GridWorld

OUT = Path("results/grid-linear-probe")


def shortest_path_moves(world: GridWorld) -> np.ndarray:
    """``(grids, 4)`` booleans: the moves that reach the plus or a grid one A* step closer to it."""
    nxt, reward, terminal = world.transitions()
    steps = world.optimal_steps()
    reach = terminal & (reward > 0)
    closer = ~terminal & (steps[np.maximum(nxt, 0)] == (steps - 1)[:, None])
    return reach | closer


def fit(world: GridWorld, grids: np.ndarray, good: np.ndarray, seed: int, iterations: int) -> np.ndarray:
    """Softmax regression of the shortest-path moves on the grids' observations: a (144, 4) weight matrix."""
    import torch

    torch.manual_seed(seed)
    x = torch.tensor(world.observe(grids, world.player[grids]))
    target = torch.tensor(good[grids] / good[grids].sum(1, keepdims=True), dtype=torch.float32)
    weights = (0.01 * torch.randn(x.shape[1], 4)).requires_grad_()
    optimizer = torch.optim.Adam([weights], lr=0.05)
    for _ in range(iterations):
        loss = -(target * torch.log_softmax(x @ weights, dim=1)).sum(1).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return weights.detach().numpy()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=1500, help="Adam steps of the fit (learning rate 0.05)")
    args = parser.parse_args(argv)
    if args.iterations < 1:
        raise NavtacticError("--iterations must be at least 1.")
    world = GridWorld()
    train, test = world.split(7500, 2500, 0)
    good = shortest_path_moves(world)
    w = fit(world, train, good, 0, args.iterations)

    def act(obs: np.ndarray) -> np.ndarray:
        return np.maximum(obs @ w, 0.0).argmax(1)

    chosen = act(world.observe(train, world.player[train]))
    data = {
        "command": "python benchmarks/grid_linear_probe.py"
        + (f" --iterations {args.iterations}" if args.iterations != 1500 else ""),
        "python": platform.python_version(),
        "train_move_accuracy": float(good[train, chosen].mean()),
        "train": evaluate(world, train, act).to_dict(),
        "test": evaluate(world, test, act).to_dict(),
    }
    atomic_write_json(OUT.with_suffix(".json"), data)
    print(f"test grids solved: {format_rate(data['test']['solved_rate'])}", file=sys.stderr)
    lines = [
        "# The NEAT start genome's network with fitted weights (linear probe)",
        "",
        "The thesis's 144 inputs linked straight to its 4 ReLU outputs (the start genome of NEAT, no hidden "
        "neuron), the 576 weights fitted to A*'s shortest-path moves on the 7,500 training grids, then played "
        "greedily for at most 10 steps like every grid learner.",
        "",
        "| figure | value |",
        "|---|---|",
        f"| test grids solved | {format_rate(data['test']['solved_rate'])} |",
        f"| training grids solved | {format_rate(data['train']['solved_rate'])} |",
        f"| shortest-path move chosen on the training grids | {format_rate(data['train_move_accuracy'])} |",
        "",
        "The thesis, for comparison: NEAT reached 43.08% after 1,000 generations of the default column "
        "(Table 4.16, one run) and 69.96% after 10,000 generations, with hidden neurons.",
        "",
        "```bash",
        data["command"],
        "```",
    ]
    atomic_write_text(OUT.with_suffix(".md"), "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except NavtacticError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
