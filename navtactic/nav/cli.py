"""Navigation commands of the navtactic CLI: route, drive, networks list and bench routing."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from navtactic.errors import NavtacticError

networks_app = typer.Typer(
    help="Road networks: the real ones in the SUMO wheel and generated recipes.", no_args_is_help=True
)

JsonFlag = Annotated[bool, typer.Option("--json", help="End with one JSON line of the results.")]
NetArg = Annotated[str, typer.Argument(help="A .net.xml(.gz) path or a known network name (networks list).")]


def _emit(result: dict, as_json: bool, text: str | None) -> None:
    if text:
        typer.echo(text)
    if as_json:
        typer.echo(json.dumps(result, sort_keys=True))


def route(
    net: NetArg,
    from_edge: Annotated[str, typer.Option("--from", help="Start edge id (counted in full).")],
    to_edge: Annotated[str, typer.Option("--to", help="Target edge id (counted in full).")],
    metric: Annotated[str, typer.Option(help="length (m) or time (s at the speed limit).")] = "time",
    close: Annotated[
        list[str] | None, typer.Option(help="Close an edge, a lane (EDGE_INDEX) or junction:ID; repeatable.")
    ] = None,
    algo: Annotated[str, typer.Option(help="astar, alt (A* with landmarks), dijkstra or qlearning.")] = "astar",
    junctions: Annotated[
        str | None,
        typer.Option(help="Junction cost model: first (SUMO's router), cheapest (sumolib) or none."),
    ] = None,
    vclass: Annotated[str, typer.Option(help="SUMO vehicle class.")] = "passenger",
    episodes_seed: Annotated[int, typer.Option("--seed", help="Seed of the Q-learning walks.")] = 0,
    plot: Annotated[Path | None, typer.Option(help="Write a PNG of the network with the route.")] = None,
    rou: Annotated[Path | None, typer.Option(help="Write the route as a SUMO .rou.xml.")] = None,
    as_json: JsonFlag = False,
) -> None:
    """The optimal route between two edges; JSON has edges, cost and settled."""
    from navtactic.nav.graph import load_graph
    from navtactic.nav.router import Closures, Router

    graph = load_graph(net, vclass)
    closures = Closures.parse(close or [], graph)
    if algo == "qlearning":
        from navtactic.nav.qlearning import QRouter

        result = QRouter(graph, metric, seed=episodes_seed).route(from_edge, to_edge, closures)
    else:
        result = Router(graph, metric, junctions).route(from_edge, to_edge, algo, closures)
    if plot is not None:
        from navtactic.nav.export import plot_route

        plot_route(graph, [result.edges], plot, closed=sorted(closures.edges))
    if rou is not None:
        from navtactic.nav.export import write_routes

        write_routes(rou, result.edges)
    unit = "s" if metric == "time" else "m"
    text = (
        f"{result.algo} {metric} route {from_edge} -> {to_edge}: {len(result.edges)} edges, "
        f"cost {result.cost:.3f} {unit}, {result.settled} settled\n  " + " ".join(result.edges)
    )
    _emit(result.to_dict(), as_json, text)


def drive(
    net: NetArg,
    from_edge: Annotated[str, typer.Option("--from", help="Start edge of the ego car.")],
    to_edge: Annotated[str, typer.Option("--to", help="Target edge of the ego car.")],
    close_at: Annotated[
        list[str] | None, typer.Option(help="TIME:EDGE - close EDGE (all lanes) at TIME seconds; repeatable.")
    ] = None,
    traffic: Annotated[int, typer.Option(help="Background vehicles from randomTrips.py.")] = 0,
    seed: Annotated[int, typer.Option(help="Seed of SUMO and of the background trips.")] = 0,
    max_time: Annotated[float, typer.Option(help="Give up after this many simulated seconds.")] = 3600.0,
    out: Annotated[Path | None, typer.Option(help="Folder for ego.rou.xml, route.png and drive.json.")] = None,
    as_json: JsonFlag = False,
) -> None:
    """Drive the ego car along our A* route in SUMO (libsumo), re-planning around closures."""
    from navtactic.nav.drive import ClosureEvent
    from navtactic.nav.drive import drive as run

    events = [ClosureEvent.parse(c) for c in close_at or []]
    r = run(net, from_edge, to_edge, events, traffic=traffic, seed=seed, max_time=max_time, out_dir=out)
    state = "arrived" if r.arrived else f"did not arrive within {max_time:g} s"
    text = (
        f"ego {state}: travel time {r.travel_time:.1f} s, distance {r.distance:.1f} m, "
        f"{r.replans} re-plans, {len(r.edges)} edges, {r.background} background vehicles\n  " + " ".join(r.edges)
    )
    d = r.to_dict()
    _emit({k: d[k] for k in ("arrived", "travel_time", "distance", "replans", "edges", "closed")}, as_json, text)
    if not r.arrived:
        raise typer.Exit(1)


def networks_list(
    build: Annotated[bool, typer.Option("--build", help="Generate recipes not yet in the cache.")] = False,
    as_json: JsonFlag = False,
) -> None:
    """Every known network: junctions, edges, lanes and whether it has a geo projection."""
    from navtactic.nav.networks import generate, known_networks, network_summary

    rows = []
    for net in known_networks():
        if net.kind == "generated" and not net.path.exists() and not build:
            rows.append({"name": net.name, "kind": net.kind, "about": net.about, "built": False})
            continue
        path = generate(net) if net.kind == "generated" else net.path
        rows.append({"name": net.name, "kind": net.kind, "about": net.about, "built": True, **network_summary(path)})
    lines = [f"{'name':<14}{'kind':<11}{'junctions':>10}{'edges':>8}{'lanes':>8}  geo  about"]
    for r in rows:
        if r["built"]:
            lines.append(
                f"{r['name']:<14}{r['kind']:<11}{r['junctions']:>10}{r['edges']:>8}{r['lanes']:>8}  "
                f"{'yes' if r['geo'] else 'no ':<4} {r['about']}"
            )
        else:
            lines.append(f"{r['name']:<14}{r['kind']:<11}{'(not built: --build)':>26}  {'':<4} {r['about']}")
    _emit({"networks": rows}, as_json, "\n".join(lines))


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
    from navtactic.nav.bench import bench_routing as run
    from navtactic.nav.bench import format_bench

    if queries <= 0:
        raise NavtacticError(f"--queries must be positive, not {queries}.")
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
    _emit(r, as_json, format_bench(r))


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
    _emit(r, as_json, text)


def register(app: typer.Typer, bench_app: typer.Typer) -> None:
    """Add the navigation commands to the navtactic app."""
    app.command("route")(route)
    app.command("drive")(drive)
    app.add_typer(networks_app, name="networks")
    networks_app.command("list")(networks_list)
    bench_app.command("routing")(bench_routing)
    bench_app.command("qlearning")(bench_qlearning)
