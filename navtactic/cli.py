"""The navtactic command line: one Typer app; it parses, calls the library and prints."""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from navtactic.errors import NavtacticError

app = typer.Typer(
    help="Two-level path planning for simulated driving: routing on SUMO networks, "
    "tactical policies on the thesis grid task and highway lanes.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
grid_app = typer.Typer(help="The thesis grid task: train and evaluate DQN and NEAT policies.", no_args_is_help=True)
tactical_app = typer.Typer(
    help="The tactical level on highway-env lanes with continuous actions.", no_args_is_help=True
)
bench_app = typer.Typer(help="Benchmarks that print their figures (and JSON with --json).", no_args_is_help=True)
app.add_typer(grid_app, name="grid")
app.add_typer(tactical_app, name="tactical")
app.add_typer(bench_app, name="bench")

JsonFlag = Annotated[bool, typer.Option("--json", help="End with one JSON line of the results.")]


def emit(result: dict, as_json: bool, text: str | None = None) -> None:
    """Print a human summary, and with --json the result as the last line."""
    if text:
        typer.echo(text)
    if as_json:
        typer.echo(json.dumps(result, sort_keys=True))


def positive(name: str, value: int | float | None) -> None:
    if value is not None and value <= 0:
        raise NavtacticError(f"{name} must be positive, not {value}.")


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


def parse_settings(items: list[str]) -> dict:
    """``KEY=VALUE`` pairs into options; VALUE is JSON where it parses (numbers, lists, null), else text."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise NavtacticError(f"--set takes KEY=VALUE, not {item!r}.")
        try:
            out[key.strip().replace("-", "_")] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip().replace("-", "_")] = value
    return out


@grid_app.command("train")
def grid_train(
    algo: Annotated[
        str,
        typer.Option(
            help="Learner: dqn (our best DQN), dqn-thesis (Algorithm 1 as written), "
            "neat (our best NEAT setup), neat-thesis (the thesis's NEAT config), "
            "hyperneat (a CPPN painting the weights on the grid's geometry)."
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
    options = {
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


@grid_app.command("eval")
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


@grid_app.command("info")
def grid_info(
    grid_size: Annotated[int, typer.Option(help="Grid side length including the border wall.")] = 6,
    walls: Annotated[int, typer.Option(help="Inner walls per grid.")] = 1,
    minus: Annotated[int, typer.Option(help="Minus items per grid.")] = 1,
    plus: Annotated[int, typer.Option(help="Plus items per grid.")] = 1,
    as_json: JsonFlag = False,
) -> None:
    """Count the grids of a task: placements, unsolvable ones dropped, grids kept."""
    from navtactic.grid.world import GridSpec, GridWorld

    world = GridWorld(GridSpec(height=grid_size, width=grid_size, walls=walls, minus=minus, plus=plus))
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


@bench_app.command("grid")
def bench_grid(
    seconds: Annotated[float, typer.Option(help="Time to spend on each side.")] = 3.0,
    batch: Annotated[int, typer.Option(help="Grids stepped at once by the batched world.")] = 4096,
    as_json: JsonFlag = False,
) -> None:
    """Environment steps per second: the batched world against the Gymnasium env, same run."""
    from navtactic.grid.bench import step_throughput

    positive("--seconds", seconds)
    positive("--batch", batch)
    r = step_throughput(seconds=seconds, batch=batch)
    emit(
        r,
        as_json,
        f"batched world: {r['batched_steps_per_s']:,.0f} steps/s; gymnasium env: "
        f"{r['gym_steps_per_s']:,.0f} steps/s; ratio {r['ratio']:.0f}x",
    )


SimOption = Annotated[
    str,
    typer.Option(
        help="Where the episodes run: stock (highway-env) or batched (navtactic's "
        "batched simulator: highway-env's dynamics, many roads at once; "
        "highway and highway-fast)."
    ),
]


@bench_app.command("highway")
def bench_highway(
    env: Annotated[list[str] | None, typer.Option(help="Scenario(s) to measure (default: all).")] = None,
    seconds: Annotated[float, typer.Option(help="Time to spend on each environment.")] = 5.0,
    compare_episodes: Annotated[
        int,
        typer.Option(
            help="Episodes of random actions on which highway-env's own "
            "code and the fast path run side by side (0: none)."
        ),
    ] = 2,
    compare_steps: Annotated[
        int, typer.Option(help="Steps of each compared episode (the next seed after an episode ends).")
    ] = 200,
    batch: Annotated[int, typer.Option(help="Environments the batched simulator steps at once.")] = 256,
    as_json: JsonFlag = False,
) -> None:
    """Environment steps per second of each highway scenario: navtactic's, highway-env's own code, the
    stock reference environment's, and the batched simulator's (with its speedup); highway-env's code
    against the fast path (bit for bit) and against the batched simulator (the largest position difference)."""
    import warnings

    from navtactic.highway.bench import throughput

    positive("--seconds", seconds)
    positive("--compare-steps", compare_steps)
    positive("--batch", batch)
    if compare_episodes < 0:
        raise NavtacticError(f"--compare-episodes must be 0 or more, not {compare_episodes}.")
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    rows = throughput(env, seconds, compare_episodes, compare_steps, batch)
    text = []
    for r in rows:
        text.append(
            f"{r['scenario']:<13} {r['navtactic_steps_per_s']:>8,.0f} steps/s, highway-env's own code "
            f"{r['stock_steps_per_s']:,.1f}"
            + (
                f"   reference {r['reference_id']}: {r['reference_steps_per_s']:,.1f} steps/s"
                if r["reference_id"]
                else ""
            )
        )
        if r["fast_steps_per_s"] is not None:
            diff = (
                ""
                if r["max_position_diff_m"] is None
                else f", max position difference {r['max_position_diff_m']:g} m over {r['batched']['steps']} steps"
                + (
                    ""
                    if r["batched"]["first_event_difference_at_step"] is None
                    else f", EVENTS DIFFER from step {r['batched']['first_event_difference_at_step']}"
                )
            )
            text.append(
                f"{'':<13} batched simulator ({r['batch']} environments): {r['fast_steps_per_s']:,.0f} "
                f"steps/s, x{r['speedup']:,.0f} over highway-env's code{diff}"
            )
        if "fast_path" in r:
            f = r["fast_path"]
            same = (
                "bit-identical"
                if f["first_difference_at_step"] is None
                else f"DIFFERENT from step {f['first_difference_at_step']}"
            )
            text.append(
                f"{'':<13} fast path {f['fast_path_steps_per_s']:,.0f} against highway-env's code "
                f"{f['stock_path_steps_per_s']:,.0f} steps/s: x{f['fast_path_speedup']:.2f}, {same} over "
                f"{f['steps']} steps (max position difference {f['max_position_diff_m']:g} m)"
            )
    emit({"scenarios": rows}, as_json, "\n".join(text))


@bench_app.command("neat-eval")
def bench_neat_eval(
    genomes: Annotated[int, typer.Option(help="Genomes of the population (evolved a few generations).")] = 10,
    grids: Annotated[int, typer.Option(help="Grids each genome plays (7,500: training set size).")] = 7500,
    seed: Annotated[int, typer.Option(help="Seed of the population and the grid sample.")] = 0,
    as_json: JsonFlag = False,
) -> None:
    """The batched NEAT evaluator against FeedForwardNetwork.activate, same genomes, same grids, same run."""
    from navtactic.grid.neat_bench import neat_eval_benchmark

    positive("--genomes", genomes)
    positive("--grids", grids)
    r = neat_eval_benchmark(genomes=genomes, grids=grids, seed=seed)
    emit(
        r,
        as_json,
        f"{r['genomes']} genomes x {r['grids']:,} grids: batched {r['batched_s']:.3f} s, "
        f"activate loop {r['loop_s']:.1f} s, speedup {r['speedup']:.0f}x, "
        f"max |output diff| {r['max_abs_diff']:.2e}",
    )


NetOption = Annotated[
    str | None, typer.Option(help="corridor: the SUMO network of the route (a path or a known name such as A10KW).")
]
FromOption = Annotated[str | None, typer.Option("--from", help="corridor: the route's start edge.")]
ToOption = Annotated[str | None, typer.Option("--to", help="corridor: the route's target edge.")]


def route_overrides(net: str | None, from_edge: str | None, to_edge: str | None) -> dict:
    """The corridor's route as env config, when --net, --from and --to are given (all or none)."""
    given = [v is not None for v in (net, from_edge, to_edge)]
    if not any(given):
        return {}
    if not all(given):
        raise NavtacticError("a corridor route needs all of --net, --from and --to.")
    return {"route": {"net": net, "from": from_edge, "to": to_edge}}


@tactical_app.command("train")
def tactical_train(
    algo: Annotated[
        str,
        typer.Option(
            help="Learner: sac, td3, ppo (continuous actions), dqn (the continuous "
            "space quantized), dqn-meta (highway-env's meta-actions), neat."
        ),
    ],
    env: Annotated[
        str, typer.Option(help="Scenario: highway-fast, highway, exit, corridor or merge (or its highway-env id).")
    ],
    out: Annotated[Path, typer.Option(help="Folder for the policy, its sidecar and checkpoints.")],
    seed: Annotated[int, typer.Option(help="Seed of the run (weights, exploration, training episodes).")] = 0,
    steps: Annotated[
        int | None,
        typer.Option(help="Environment steps to train (default: the learner's own budget); neat: generations."),
    ] = None,
    minutes: Annotated[
        float | None,
        typer.Option(
            help="Stop after this many minutes of wall time (schedules "
            "such as dqn's exploration still run over --steps or the "
            "learner's own budget: give both)."
        ),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="A learner option as KEY=VALUE (VALUE read as JSON, else as text); repeatable."),
    ] = None,
    env_set: Annotated[
        list[str] | None,
        typer.Option(
            help="A highway-env config key as KEY=VALUE on top of the scenario's (e.g. vehicles_density=1.5)."
        ),
    ] = None,
    net: NetOption = None,
    from_edge: FromOption = None,
    to_edge: ToOption = None,
    resume: Annotated[bool, typer.Option("--resume", help="Continue from the checkpoint in --out.")] = False,
    workers: Annotated[int, typer.Option(help="neat: processes evaluating genomes.")] = 1,
    sim: SimOption = "stock",
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    as_json: JsonFlag = False,
) -> None:
    """Train a tactical policy on a highway scenario and save it into OUT (evaluate it with `tactical eval OUT`)."""
    import warnings

    positive("--steps", steps)
    positive("--minutes", minutes)
    positive("--workers", workers)
    warnings.filterwarnings("ignore", category=DeprecationWarning)  # highway-env's "out of date" notices
    options, overrides = parse_settings(set_ or []), parse_settings(env_set or [])
    overrides.update(route_overrides(net, from_edge, to_edge))
    from navtactic.highway.train import HighwayTrainJob
    from navtactic.registry import level

    trainer = level("highway").trainer(algo)
    job = HighwayTrainJob(
        algo=algo,
        env=env,
        seed=seed,
        out=out,
        steps=steps,
        minutes=minutes,
        options=options,
        overrides=overrides,
        workers=workers,
        progress=progress and not as_json,
        resume=resume,
        simulator=sim,
    )
    _, summary = trainer.train(job)
    emit(
        summary,
        as_json,
        f"{algo} on {env}, seed {seed}: {summary['train_steps']} steps in "
        f"{summary['train_seconds']:.0f} s, saved to {out}",
    )


@tactical_app.command("eval")
def tactical_eval(
    model: Annotated[Path | None, typer.Argument(help="A folder written by `tactical train`.")] = None,
    baseline: Annotated[
        str | None,
        typer.Option(
            help="Instead of a model: idm (IDM+MOBIL), lane (keeps its "
            "lane), or an audit policy: stand-still, turn-around, spin, "
            "weave, leave-road."
        ),
    ] = None,
    env: Annotated[
        str | None,
        typer.Option(
            help="Scenario: highway-fast, highway, exit, corridor or merge "
            "(a model: by default the one it was trained on)."
        ),
    ] = None,
    episodes: Annotated[int, typer.Option(help="Evaluation episodes (their seeds are disjoint from training's).")] = 20,
    seed: Annotated[int, typer.Option(help="Which block of evaluation seeds (the same for every policy).")] = 0,
    gif: Annotated[Path | None, typer.Option(help="Also write the first episode as an animated GIF.")] = None,
    net: NetOption = None,
    from_edge: FromOption = None,
    to_edge: ToOption = None,
    sim: SimOption = "stock",
    as_json: JsonFlag = False,
) -> None:
    """Evaluate a trained model or a driver: collision, off-road, speed, return and progress, with 95% intervals."""
    import warnings

    from navtactic.highway.evaluation import evaluate, format_interval

    positive("--episodes", episodes)
    warnings.filterwarnings("ignore", category=DeprecationWarning)  # highway-env's "out of date" notices
    name, policy, env_name, overrides = tactical_policy(model, baseline, env)
    overrides = {**overrides, **route_overrides(net, from_edge, to_edge)}
    if gif is not None:
        from navtactic.highway.evaluation import write_gif

        write_gif(env_name, policy, gif, seed=seed, episodes=episodes, overrides=overrides)
    started = time.perf_counter()
    _, summary = evaluate(env_name, policy, episodes=episodes, seed=seed, overrides=overrides, simulator=sim)
    summary["eval_seconds"] = round(time.perf_counter() - started, 3)
    rows = [
        ("collision rate", "collision_rate", 100, "%"),
        ("off-road rate", "offroad_rate", 100, "%"),
        ("mean forward speed", "mean_speed", 1, " m/s"),
        ("mean return", "mean_return", 1, ""),
        ("mean progress", "mean_progress_m", 1, " m"),
    ]
    if "route_completion_rate" in summary:
        rows.append(("route completion", "route_completion_rate", 100, "%"))
    text = [f"{name} on {env_name}, {summary['episodes']} episodes (mean [95% interval]):"]
    for label, key, scale, unit in rows:
        text.append(f"  {label:<20} {format_interval(summary, key, scale, unit=unit)}")
    emit({"policy": name, "env": env_name, "simulator": sim, **summary}, as_json, "\n".join(text))


def tactical_policy(model: Path | None, baseline: str | None, env: str | None) -> tuple[str, object, str, dict]:
    """What `tactical eval` evaluates: (name, policy, scenario, overrides) of a model folder, a baseline of the
    registry or an audit policy; a model drives where it was trained unless ``env`` names another scenario
    (:func:`~navtactic.highway.evaluation.policy_task`)."""
    from navtactic.highway.drivers import HACKS, driver
    from navtactic.highway.evaluation import policy_task
    from navtactic.highway.scenarios import scenario
    from navtactic.registry import learners, load_policy

    if (model is None) == (baseline is None):
        raise NavtacticError("name either a model folder or --baseline, not both or neither.")
    if baseline is not None:
        if env is None:
            raise NavtacticError("--baseline needs --env, the scenario to drive in.")
        scenario(env)
        made = {e.name: e for e in learners("highway", "baseline")}
        if baseline in made:
            return baseline, made[baseline].make(), env, {}
        if baseline not in HACKS:
            raise NavtacticError(f"unknown driver {baseline!r}; choose one of {', '.join([*made, *HACKS])}.")
        return baseline, driver(baseline), env, {}
    policy, sidecar = load_policy(model, "highway")
    env_name, overrides = policy_task(sidecar, env)
    return f"{sidecar['kind']} ({model})", policy, env_name, overrides


@app.command("run")
def batch_run(
    scenarios: Annotated[list[Path], typer.Argument(help="Scenario files (TOML), e.g. scenarios/quickstart.toml.")],
    out: Annotated[
        Path | None,
        typer.Option(
            help="Results folder (default: runs/<scenario name>); rerunning the same command finishes what is missing."
        ),
    ] = None,
    workers: Annotated[int, typer.Option(help="Cells run at once, each in its own process.")] = 1,
    backend: Annotated[str, typer.Option(help="local (a process pool) or ray (Ray tasks).")] = "local",
    ray_address: Annotated[
        str | None, typer.Option(help="ray: an existing cluster (HOST:PORT or auto) instead of a local Ray instance.")
    ] = None,
    only: Annotated[
        list[str] | None,
        typer.Option(help="Run only this experiment of the scenarios (repeat for more), e.g. --only table-4-6."),
    ] = None,
    reuse: Annotated[
        list[Path] | None,
        typer.Option(
            help="Another results folder whose trained policies are "
            "copied where a cell has the same training inputs, "
            "instead of training again (repeat for more)."
        ),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Run every policy of the scenarios on the same seeds: train (or reuse), evaluate, report."""
    from navtactic.batch.runner import run_batch

    r = run_batch(
        list(scenarios),
        out,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        command=["navtactic", *sys.argv[1:]],
        only=only,
        reuse=reuse,
    )
    text = r["report"].pop("markdown")
    emit(r, as_json, f"{r['cells']} cells ({r['ran']} run now, {r['reused']} already stored) in {r['out']}\n{text}")


@app.command("report")
def batch_report(
    directory: Annotated[Path, typer.Argument(help="A results folder written by `navtactic run`.")],
    plots: Annotated[bool, typer.Option(help="Also redraw the PNG plots.")] = True,
    partial: Annotated[
        bool,
        typer.Option(
            help="Report the cells committed so far of an unfinished batch (summary.md says how many are left out)."
        ),
    ] = False,
    as_json: JsonFlag = False,
) -> None:
    """Rebuild episodes.csv, summary.csv, summary.md and the plots of a batch from its stored rows (runs nothing)."""
    from navtactic.batch.report import build_report

    r = build_report(directory, plots=plots, partial=partial)
    text = r.pop("markdown")
    emit(r, as_json, text)


@app.command("compare")
def batch_compare(
    a: Annotated[Path, typer.Argument(help="A results folder written by `navtactic run`.")],
    b: Annotated[Path, typer.Argument(help="Another one.")],
    out: Annotated[Path | None, typer.Option(help="Also write the comparison as markdown to this file.")] = None,
    as_json: JsonFlag = False,
) -> None:
    """Two result sets side by side: each figure's difference (B - A) and a significance test on the per-seed
    figures (Welch's t-test; baselines: over episodes)."""
    from navtactic.batch.compare import compare

    r = compare(a, b)
    if out is not None:
        from navtactic.artifacts import atomic_write_text

        atomic_write_text(out, r["markdown"])
    text = r.pop("markdown")
    emit(r, as_json, text)


from navtactic.nav.cli import register as _register_nav  # noqa: E402

_register_nav(app, bench_app)


class Terminated(SystemExit):
    """SIGTERM, raised in the main thread: it passes every ``except Exception`` as Ctrl-C's KeyboardInterrupt
    does, so both take the same way out (the batch runner ends its workers; what is committed stays, and a
    training resumes from its checkpoint), and the process exits with 143."""

    def __init__(self) -> None:
        super().__init__(143)


def _terminated(signum: int, frame: object) -> None:
    raise Terminated()


def _ours() -> bool:
    return signal.getsignal(signal.SIGTERM) is _terminated


def _block_sigterm_for_fork() -> None:
    if _ours():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})


def _unblock_sigterm_in_parent() -> None:
    if _ours():
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


def _default_sigterm_in_child() -> None:
    """A process forked while :func:`main`'s handler is installed (a learner's fork pool) gets the default back:
    SIGTERM kills it at once, which a pool's ``terminate`` (it sends SIGTERM, then waits) relies on. The signal
    is blocked across the fork, so one sent before this reset waits and then kills, instead of reaching the
    inherited handler (which would only unwind the worker) or being lost."""
    if _ours():
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


os.register_at_fork(
    before=_block_sigterm_for_fork, after_in_parent=_unblock_sigterm_in_parent, after_in_child=_default_sigterm_in_child
)


def main() -> None:
    """Entry point: run the app; library errors become one sentence on stderr and their exit code; Ctrl-C
    ends it with 130 (typer's way), SIGTERM with 143."""
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        app(prog_name="navtactic")  # the usage lines name the command, also under python -m navtactic
    except NavtacticError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except Terminated:
        typer.echo("terminated.", err=True)
        raise
    except KeyboardInterrupt:
        typer.echo("interrupted.", err=True)
        sys.exit(130)
    finally:  # main called in-process (the tests) leaves the caller's handler as it was
        signal.signal(signal.SIGTERM, previous)
