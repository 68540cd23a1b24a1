"""The grid commands: train, evaluate and count policies of the thesis grid task."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from navtactic import registry
from navtactic.cli.options import JsonFlag, emit, parse_settings, positive
from navtactic.errors import NavtacticError
from navtactic.seeding import check_seed

app = typer.Typer(help="The thesis grid task: train and evaluate DQN and NEAT policies.", no_args_is_help=True)


def parse_hidden(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        sizes = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise NavtacticError(f"--hidden takes comma-separated layer sizes such as 150,200, not {text!r}.") from None
    if not sizes or any(s <= 0 for s in sizes):
        raise NavtacticError(f"--hidden needs at least one positive layer size, not {text!r}.")
    return sizes


@app.command("train")
def grid_train(
    algo: Annotated[
        str,
        typer.Option(
            help=f"Learner: {registry.level('grid').help_text('learner')} (navtactic learners grid: their options)."
        ),
    ],
    out: Annotated[Path, typer.Option(help="Folder for the policy, its sidecar, curve and plot.")],
    seed: Annotated[int, typer.Option(help="Seed of the learner (weights, exploration, evolution).")] = 0,
    train_grids: Annotated[int, typer.Option(help="Training grids of the split.")] = 7500,
    test_grids: Annotated[int, typer.Option(help="Test grids of the split.")] = 2500,
    split_seed: Annotated[int, typer.Option(help="Seed of the train/test split (fixed across learner seeds).")] = 0,
    grid_size: Annotated[int, typer.Option(help="Grid side length including the border wall.")] = 6,
    walls: Annotated[int, typer.Option(help="Inner walls per grid.")] = 1,
    minus: Annotated[int, typer.Option(help="Minus items per grid.")] = 1,
    plus: Annotated[int, typer.Option(help="Plus items per grid.")] = 1,
    reward: Annotated[str, typer.Option(help="thesis (+10/-10/-1) or steps (plus pays 11 - steps).")] = "thesis",
    epochs: Annotated[int | None, typer.Option(help="Passes over the training grids (dqn-thesis: 1).")] = None,
    updates: Annotated[int | None, typer.Option(help="dqn: gradient updates.")] = None,
    gamma: Annotated[float | None, typer.Option(help="Discount factor γ (the thesis does not state it).")] = None,
    lr: Annotated[float | None, typer.Option(help="Learning rate.")] = None,
    hidden: Annotated[str | None, typer.Option(help="Hidden layer sizes, comma-separated (e.g. 150,200).")] = None,
    optimizer: Annotated[str | None, typer.Option(help="sgd, momentum, adam, rmsprop or adagrad.")] = None,
    max_repeats: Annotated[int | None, typer.Option(help="dqn-thesis: plays of an unsolved grid (4.1.9).")] = None,
    generations: Annotated[int | None, typer.Option(help="neat: generations to evolve.")] = None,
    minutes: Annotated[float | None, typer.Option(help="Stop after this many minutes of wall time.")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue from the latest checkpoint in --out.")] = False,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Any other learner option as KEY=VALUE (VALUE read as JSON, else as text); repeatable."
        ),
    ] = None,
    neat_config: Annotated[
        Path | None,
        typer.Option(
            help="neat*: neat-python config file (default: the shipped fast.cfg for neat, thesis.cfg for neat-thesis)."
        ),
    ] = None,
    neat_set: Annotated[list[str] | None, typer.Option(help="neat*: Section.key=value.")] = None,
    encoding: Annotated[
        str | None,
        typer.Option(
            help="neat*: items (144, each item layer holds its items only; neat-thesis's default), thesis (144, "
            "the wall layer with the border cells), compact (16) or ego (144, seen from the player; neat's "
            "default)."
        ),
    ] = None,
    weights_first: Annotated[int | None, typer.Option(help="neat*: weight-only generations.")] = None,
    checkpoint_every: Annotated[int | None, typer.Option(help="neat*: generations per checkpoint.")] = None,
    workers: Annotated[int | None, typer.Option(help="neat*: processes evaluating genomes.")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    as_json: JsonFlag = False,
) -> None:
    """Train a grid policy, save it into OUT and print its Table 4.13 figures."""
    check_seed(seed, "--seed")
    check_seed(split_seed, "--split-seed")
    from navtactic.grid.job import GridTrainJob
    from navtactic.grid.level import train_grid_policy
    from navtactic.grid.metrics import GridMetrics, format_table
    from navtactic.grid.world import GridSpec

    for name, value in (
        ("--train-grids", train_grids),
        ("--epochs", epochs),
        ("--updates", updates),
        ("--lr", lr),
        ("--generations", generations),
        ("--minutes", minutes),
        ("--max-repeats", max_repeats),
    ):
        positive(name, value)
    if test_grids < 0:
        raise NavtacticError(f"--test-grids must not be negative, not {test_grids}.")
    if gamma is not None and not 0 <= gamma <= 1:
        raise NavtacticError(f"--gamma must lie in [0, 1], not {gamma}.")
    spec = GridSpec(height=grid_size, width=grid_size, walls=walls, minus=minus, plus=plus, reward=reward)
    options: dict[str, Any] = {
        "epochs": epochs,
        "updates": updates,
        "gamma": gamma,
        "lr": lr,
        "hidden": parse_hidden(hidden),
        "optimizer": optimizer,
        "max_repeats": max_repeats,
        "generations": generations,
        "minutes": minutes,
    }
    options.update(
        {
            "neat_config": neat_config,
            "neat_set": neat_set or None,
            "encoding": encoding,
            "weights_first": weights_first,
            "checkpoint_every": checkpoint_every,
            "workers": workers,
        }
    )
    options.update(parse_settings(set_ or []))
    job = GridTrainJob(
        algo=algo,
        seed=seed,
        out=out,
        spec=spec,
        train_grids=train_grids,
        test_grids=test_grids,
        split_seed=split_seed,
        options={k: v for k, v in options.items() if v is not None},
        progress=progress and not as_json,
        resume=resume,
    )
    summary = train_grid_policy(job)
    m = summary["metrics"]
    table = format_table({name: GridMetrics(**m[name]) for name in ("train", "test", "all")})
    emit(summary, as_json, f"{algo} seed {seed}: trained in {summary['train_seconds']:.1f} s, saved to {out}\n{table}")


@app.command("eval")
def grid_eval(
    model: Annotated[Path, typer.Argument(help="A policy folder written by 'navtactic grid train'.")],
    split: Annotated[str, typer.Option(help="test, train or all (43,472 grids for the thesis task).")] = "test",
    as_json: JsonFlag = False,
) -> None:
    """Evaluate a saved grid policy: the Table 4.13 figures on the chosen grid set."""
    from navtactic.grid.level import evaluate_policy_dir
    from navtactic.grid.metrics import format_table

    metrics, sidecar = evaluate_policy_dir(model, split)
    emit(
        {"kind": sidecar["kind"], "split": split, **metrics.to_dict()},
        as_json,
        f"{sidecar['kind']} policy {model} on the {split} grids\n{format_table({split: metrics})}",
    )


@app.command("info")
def grid_info(
    grid_size: Annotated[int, typer.Option(help="Grid side length including the border wall.")] = 6,
    walls: Annotated[int, typer.Option(help="Inner walls per grid.")] = 1,
    minus: Annotated[int, typer.Option(help="Minus items per grid.")] = 1,
    plus: Annotated[int, typer.Option(help="Plus items per grid.")] = 1,
    as_json: JsonFlag = False,
) -> None:
    """Count the grids of a task: placements, unsolvable ones dropped, grids kept."""
    from navtactic.grid.world import GridSpec, shared_world

    world = shared_world(GridSpec(height=grid_size, width=grid_size, walls=walls, minus=minus, plus=plus))
    result = {
        "placements": world.placements,
        "dropped": world.dropped,
        "grids": len(world),
        "obs_size": world.spec.obs_size,
    }
    emit(
        result,
        as_json,
        f"{world.placements:,} placements, {world.dropped:,} unsolvable dropped, "
        f"{len(world):,} grids; observation of {world.spec.obs_size} values",
    )
