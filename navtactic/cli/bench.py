"""The benchmark commands: each prints its figures (and JSON with --json), measured against a reference in the
same run."""

from __future__ import annotations

from typing import Annotated

import typer

from navtactic.cli.options import JsonFlag, NetArg, emit, positive
from navtactic.errors import NavtacticError
from navtactic.seeding import check_seed

app = typer.Typer(help="Benchmarks that print their figures (and JSON with --json).", no_args_is_help=True)


@app.command("grid")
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


@app.command("highway")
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


@app.command("neat-eval")
def bench_neat_eval(
    genomes: Annotated[int, typer.Option(help="Genomes of the population (evolved a few generations).")] = 10,
    grids: Annotated[int, typer.Option(help="Grids each genome plays (7,500: training set size).")] = 7500,
    seed: Annotated[int, typer.Option(help="Seed of the population and the grid sample.")] = 0,
    as_json: JsonFlag = False,
) -> None:
    """The batched NEAT evaluator against FeedForwardNetwork.activate, same genomes, same grids, same run."""
    check_seed(seed, "--seed")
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


@app.command("routing")
def bench_routing(
    net: NetArg,
    queries: Annotated[int, typer.Option(help="Random reachable pairs to route.")] = 1000,
    seed: Annotated[int, typer.Option(help="Seed of the pairs and the landmarks.")] = 0,
    landmarks: Annotated[int, typer.Option(help="ALT landmarks.")] = 16,
    sumolib_queries: Annotated[
        int | None, typer.Option(help="Route only the first N pairs with sumolib (slow on big networks).")
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """navtactic A* against libsumo dijkstra/astar and sumolib on the same pairs, same run."""
    check_seed(seed, "--seed")
    from navtactic.nav.bench import bench_routing as run
    from navtactic.nav.bench import format_bench

    positive("--queries", queries)
    if landmarks < 0:
        raise NavtacticError(f"--landmarks must not be negative, not {landmarks}.")
    r = run(
        net,
        queries=queries,
        seed=seed,
        landmarks=landmarks,
        sumolib_queries=sumolib_queries,
        progress=None if as_json else typer.echo,
    )
    emit(r, as_json, format_bench(r))


@app.command("qlearning")
def bench_qlearning(
    net: NetArg,
    targets: Annotated[int, typer.Option(help="Random targets to train for.")] = 5,
    seed: Annotated[int, typer.Option(help="Seed of the targets and the walks.")] = 0,
    metric: Annotated[str, typer.Option(help="length or time.")] = "time",
    discount: Annotated[str, typer.Option(help="cost (γ per mean arc cost) or step (the thesis).")] = "cost",
    epochs: Annotated[int, typer.Option(help="Passes with every edge as a start.")] = 1,
    as_json: JsonFlag = False,
) -> None:
    """The Q-learning router next to A*: arrival and optimality shares, training and query time."""
    check_seed(seed, "--seed")
    from navtactic.nav.qlearning import q_report

    if targets <= 0 or epochs <= 0:
        raise NavtacticError("--targets and --epochs must be positive.")
    r = q_report(net, targets=targets, seed=seed, metric=metric, discount=discount, epochs=epochs)
    text = (
        f"{r['network']}: {r['targets']} targets, {r['starts']} starts; greedy Q arrives "
        f"{r['arrive_share']:.1%}, at A*'s cost {r['optimal_share_of_arrived']:.1%} of those; "
        f"training {r['train_s_per_target']:.3f} s/target; query Q {r['q_query_ms']:.4f} ms, "
        f"A* {r['astar_query_ms']:.4f} ms"
    )
    emit(r, as_json, text)
