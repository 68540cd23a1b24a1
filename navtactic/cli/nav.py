"""The navigation commands: route between two edges, drive in SUMO, list the known road networks."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from navtactic.cli.options import JsonFlag, NetArg, emit
from navtactic.seeding import check_seed

networks_app = typer.Typer(
    help="Road networks: the real ones in the SUMO wheel and generated recipes.", no_args_is_help=True
)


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
    check_seed(episodes_seed, "--seed")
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
    emit(result.to_dict(), as_json, text)


def drive(
    net: NetArg,
    from_edge: Annotated[str, typer.Option("--from", help="Start edge of the ego car.")],
    to_edge: Annotated[str, typer.Option("--to", help="Target edge of the ego car.")],
    close_at: Annotated[
        list[str] | None, typer.Option(help="TIME:EDGE - close EDGE (all lanes) at TIME seconds; repeatable.")
    ] = None,
    traffic: Annotated[int, typer.Option(help="Background vehicles from randomTrips.py.")] = 0,
    along: Annotated[
        int, typer.Option(help="Cars that start around the ego on the route and follow it (as the corridor's).")
    ] = 0,
    seed: Annotated[int, typer.Option(help="Seed of SUMO, of the traffic and of the policy's start.")] = 0,
    max_time: Annotated[float, typer.Option(help="Give up after this many simulated seconds.")] = 3600.0,
    policy: Annotated[
        Path | None, typer.Option(help="A trained highway policy's folder: it drives the ego, one decision a step.")
    ] = None,
    baseline: Annotated[
        str, typer.Option(help="Who drives without --policy: sumo (SUMO's own models), idm (IDM+MOBIL) or lane.")
    ] = "sumo",
    out: Annotated[Path | None, typer.Option(help="Folder for ego.rou.xml, route.png and drive.json.")] = None,
    as_json: JsonFlag = False,
) -> None:
    """Drive the ego car along our A* route in SUMO (libsumo), re-planning around closures; SUMO's models drive
    it, or a tactical policy (--policy) or baseline (--baseline idm) does, seeing SUMO's traffic as its corridor."""
    check_seed(seed, "--seed")
    from navtactic.errors import NavtacticError
    from navtactic.sumo.drive import ClosureEvent
    from navtactic.sumo.drive import drive as run

    events = [ClosureEvent.parse(c) for c in close_at or []]
    if policy is not None and baseline != "sumo":
        raise NavtacticError("--policy and --baseline name who drives: give one of them.")
    ego = None
    if policy is not None or baseline != "sumo":
        from navtactic.sumo.drivers import controller

        ego = controller(None if policy is None else str(policy), baseline, seed)
    r = run(
        net,
        from_edge,
        to_edge,
        events,
        traffic=traffic,
        seed=seed,
        max_time=max_time,
        out_dir=out,
        controller=ego,
        along=along,
    )
    state = "arrived" if r.arrived else f"did not arrive within {max_time:g} s"
    if r.tactical is not None:
        state = "arrived" if r.arrived else f"did not arrive: {r.tactical['end']}"
    text = (
        f"ego ({r.driver}) {state}: travel time {r.travel_time:.1f} s, distance {r.distance:.1f} m, "
        f"{r.replans} re-plans, {len(r.edges)} edges, {r.background} background vehicles\n  " + " ".join(r.edges)
    )
    if r.tactical is not None:
        f = r.tactical
        text += (
            f"\n  mean speed {f['mean_speed']:.2f} m/s, {f['lane_changes']} lane changes, {f['overtakes']} overtakes, "
            f"{f['near_misses']} near misses, {f['red_lights']} red lights run, {f['hard_brakes']} hard brakes "
            f"({f['imposed_hard_brakes']} imposed on cars behind), {r.teleports} teleports"
        )
    d = r.to_dict()
    keys = ("arrived", "travel_time", "distance", "replans", "edges", "closed", "driver", "tactical", "teleports")
    emit({k: d[k] for k in keys}, as_json, text)
    if not r.arrived:
        raise typer.Exit(1)


@networks_app.command("list")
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
    emit({"networks": rows}, as_json, "\n".join(lines))
