"""The tactical commands: train and evaluate policies on highway-env lanes with continuous actions."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from navtactic import registry
from navtactic.cli.options import JsonFlag, emit, parse_settings, positive
from navtactic.errors import NavtacticError
from navtactic.seeding import check_seed

app = typer.Typer(help="The tactical level on highway-env lanes with continuous actions.", no_args_is_help=True)

SimOption = Annotated[
    str,
    typer.Option(
        help="Where the episodes run: stock (highway-env) or batched (navtactic's "
        "batched simulator: highway-env's dynamics, many roads at once; "
        "highway and highway-fast)."
    ),
]


NetOption = Annotated[
    str | None, typer.Option(help="corridor: the SUMO network of the route (a path or a known name such as A10KW).")
]
FromOption = Annotated[str | None, typer.Option("--from", help="corridor: the route's start edge.")]
ToOption = Annotated[str | None, typer.Option("--to", help="corridor: the route's target edge.")]
EnvSetOption = Annotated[
    list[str] | None,
    typer.Option(
        help="A highway-env config key as KEY=VALUE on top of the scenario's (e.g. vehicles_density=1.5, "
        "signals=true on the corridor, collision_cost=5); VALUE read as JSON, else as text; repeatable."
    ),
]


def route_overrides(net: str | None, from_edge: str | None, to_edge: str | None) -> dict:
    """The corridor's route as env config, when --net, --from and --to are given (all or none)."""
    given = [v is not None for v in (net, from_edge, to_edge)]
    if not any(given):
        return {}
    if not all(given):
        raise NavtacticError("a corridor route needs all of --net, --from and --to.")
    return {"route": {"net": net, "from": from_edge, "to": to_edge}}


@app.command("train")
def tactical_train(
    algo: Annotated[
        str,
        typer.Option(
            help=f"Learner: {registry.level('highway').help_text('learner')} (navtactic learners highway: their "
            "options)."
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
    env_set: EnvSetOption = None,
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
    check_seed(seed, "--seed")
    import warnings

    positive("--steps", steps)
    positive("--minutes", minutes)
    positive("--workers", workers)
    warnings.filterwarnings("ignore", category=DeprecationWarning)  # highway-env's "out of date" notices
    options, overrides = parse_settings(set_ or []), parse_settings(env_set or [])
    overrides.update(route_overrides(net, from_edge, to_edge))
    from navtactic.highway.job import HighwayTrainJob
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
    assert trainer.train is not None  # Level.trainer gives learners that train
    _, summary = trainer.train(job)
    emit(
        summary,
        as_json,
        f"{algo} on {env}, seed {seed}: {summary['train_steps']} steps in "
        f"{summary['train_seconds']:.0f} s, saved to {out}",
    )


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
            make = made[baseline].make
            assert make is not None  # a highway baseline is a driver made afresh
            return baseline, make(), env, {}
        if baseline not in HACKS:
            raise NavtacticError(f"unknown driver {baseline!r}; choose one of {', '.join([*made, *HACKS])}.")
        return baseline, driver(baseline), env, {}
    assert model is not None  # exactly one of model and baseline is given
    policy, sidecar = load_policy(model, "highway")
    env_name, overrides = policy_task(sidecar, env)
    return f"{sidecar['kind']} ({model})", policy, env_name, overrides


@app.command("eval")
def tactical_eval(
    model: Annotated[Path | None, typer.Argument(help="A folder written by `tactical train`.")] = None,
    baseline: Annotated[
        str | None,
        typer.Option(
            help=f"Instead of a model: a baseline, {registry.level('highway').help_text('baseline')}; or an audit "
            "policy: stand-still, turn-around, spin, weave, leave-road."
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
    env_set: EnvSetOption = None,
    net: NetOption = None,
    from_edge: FromOption = None,
    to_edge: ToOption = None,
    sim: SimOption = "stock",
    as_json: JsonFlag = False,
) -> None:
    """Evaluate a trained model or a driver: collision, off-road, speed, return and progress, with 95% intervals."""
    check_seed(seed, "--seed")
    import warnings

    from navtactic.highway.evaluation import evaluate, format_interval

    positive("--episodes", episodes)
    warnings.filterwarnings("ignore", category=DeprecationWarning)  # highway-env's "out of date" notices
    name, policy, env_name, overrides = tactical_policy(model, baseline, env)
    overrides = {**overrides, **parse_settings(env_set or []), **route_overrides(net, from_edge, to_edge)}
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
    behaviour = [
        ("lane changes", "lane_changes", 1, ""),
        ("changing lanes", "lane_change_share", 100, "% of the time"),
        ("overtakes", "overtakes", 1, ""),
        ("time headway", "mean_headway_s", 1, " s"),
    ]
    rows.extend(row for row in behaviour if row[1] in summary)
    text = [f"{name} on {env_name}, {summary['episodes']} episodes (mean [95% interval]):"]
    for label, key, scale, unit in rows:
        text.append(f"  {label:<20} {format_interval(summary, key, scale, unit=unit)}")
    emit({"policy": name, "env": env_name, "simulator": sim, **summary}, as_json, "\n".join(text))
