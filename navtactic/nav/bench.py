"""The routing benchmark: the same random reachable pairs through navtactic, libsumo and sumolib, same run."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from navtactic.nav.graph import compile_graph
from navtactic.nav.networks import read_sumolib_net, resolve_network
from navtactic.nav.reference import best_of, libsumo_routes, sumolib_routes
from navtactic.nav.router import Router


def same_cost(a: float | None, b: float | None) -> bool:
    """Costs agree up to float summation order (1e-9 relative, 1e-6 absolute); None means no route."""
    if a is None or b is None:
        return a is None and b is None
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-6)


def reachable_pairs(router: Router, count: int, seed: int) -> list[tuple[int, int]]:
    """``count`` random (start, target) pairs of distinct usable edges with a route between them."""
    g = router.graph
    rng = np.random.default_rng(seed)
    ids = np.flatnonzero(g.usable)
    pairs: list[tuple[int, int]] = []
    tries = 0
    while len(pairs) < count:
        tries += 1
        if tries > 50 * count + 1000:
            break
        a, b = (int(x) for x in rng.choice(ids, 2))
        if a != b and math.isfinite(router.indices(a, b, "dijkstra")[0]):
            pairs.append((a, b))
    return pairs


T = TypeVar("T")


def _timed(fn: Callable[[], T]) -> tuple[T, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def bench_routing(
    spec: str,
    queries: int = 1000,
    seed: int = 0,
    landmarks: int = 16,
    sumolib_queries: int | None = None,
    libsumo: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Route the same pairs with navtactic (ALT and plain A*), libsumo dijkstra/astar and sumolib."""
    say = progress or (lambda _msg: None)
    path = resolve_network(spec)
    net, load_s = _timed(lambda: read_sumolib_net(path))
    graph, compile_s = _timed(lambda: compile_graph(net, path))
    (rt, rl), prep_s = _timed(
        lambda: (
            Router(graph, "time", landmarks=landmarks, seed=seed),
            Router(graph, "length", landmarks=landmarks, seed=seed),
        )
    )
    pairs = reachable_pairs(rt, queries, seed)
    ids = [(graph.edge_ids[a], graph.edge_ids[b]) for a, b in pairs]
    n = len(ids)
    say(f"{path.name}: {graph.n_edges} edges, {graph.n_arcs} arcs, {n} reachable pairs")
    for a, b in ids[:5]:  # warm-up (numba dispatch)
        rt.route(a, b, "alt")
        rt.route(a, b, "astar")
        rl.route(a, b, "alt")
    alt_t, alt_s, passes = best_of(lambda: [rt.route(a, b, "alt") for a, b in ids])
    astar_t, astar_s, _ = best_of(lambda: [rt.route(a, b, "astar") for a, b in ids])
    dij_t, dij_s, _ = best_of(lambda: [rt.route(a, b, "dijkstra") for a, b in ids])
    alt_l, alt_l_s, _ = best_of(lambda: [rl.route(a, b, "alt") for a, b in ids])
    ours_time = [r.cost for r in alt_t]
    result: dict = {
        "network": str(spec) if not Path(str(spec)).exists() else path.name,
        "edges": graph.n_edges,
        "arcs": graph.n_arcs,
        "junctions": len(graph.junction_ids),
        "queries": n,
        "seed": seed,
        "landmarks": landmarks,
        "load_s": round(load_s, 3),
        "compile_s": round(compile_s, 3),
        "prepare_s": round(prep_s, 3),
        "navtactic_passes": passes,
        "navtactic_ms": 1e3 * alt_s / n,
        "navtactic_astar_ms": 1e3 * astar_s / n,
        "navtactic_dijkstra_ms": 1e3 * dij_s / n,
        "navtactic_length_ms": 1e3 * alt_l_s / n,
        "settled_alt": float(np.mean([r.settled for r in alt_t])),
        "settled_astar": float(np.mean([r.settled for r in astar_t])),
        "settled_dijkstra": float(np.mean([r.settled for r in dij_t])),
    }
    internal = sum(not same_cost(a.cost, b.cost) for a, b in zip(alt_t, astar_t, strict=True))
    internal += sum(not same_cost(a.cost, b.cost) for a, b in zip(alt_t, dij_t, strict=True))
    result["internal_mismatches"] = internal
    mismatches = internal
    if libsumo:
        say("libsumo dijkstra ...")
        ref_d = libsumo_routes(path, ids, "dijkstra")
        say("libsumo astar ...")
        ref_a = libsumo_routes(path, ids, "astar")
        time_mm = sum(not same_cost(o, r) for o, r in zip(ours_time, ref_d["costs"], strict=True))
        result.update(
            {
                "libsumo_dijkstra_ms": 1e3 * ref_d["seconds"] / n,
                "libsumo_astar_ms": 1e3 * ref_a["seconds"] / n,
                "libsumo_passes": [ref_d["passes"], ref_a["passes"]],
                "time_mismatches": time_mm,
                "libsumo_astar_worse": sum(
                    r is not None and r > o + 1e-6 for o, r in zip(ours_time, ref_a["costs"], strict=True)
                ),
                # ours is exact: SUMO's astar can only be worse, never better, and never miss a route
                "libsumo_astar_better": sum(
                    r is None or r < o - 1e-6 for o, r in zip(ours_time, ref_a["costs"], strict=True)
                ),
            }
        )
        mismatches += time_mm
    m = n if sumolib_queries is None else min(n, sumolib_queries)
    say(f"sumolib on {m} pairs ...")
    ref_s = sumolib_routes(net, ids[:m])
    length_mm = sum(not same_cost(r.cost, c) for r, c in zip(alt_l[:m], ref_s["costs"], strict=True))
    result.update(
        {
            "sumolib_ms": 1e3 * ref_s["seconds"] / max(m, 1),
            "sumolib_queries": m,
            "sumolib_passes": ref_s["passes"],
            "length_mismatches": length_mm,
        }
    )
    mismatches += length_mm
    result["cost_mismatches"] = mismatches
    for ref in ("libsumo_dijkstra_ms", "libsumo_astar_ms"):
        if ref in result:
            result[f"ratio_{ref[:-3]}"] = result["navtactic_ms"] / result[ref]
            result[f"ratio_astar_{ref[:-3]}"] = result["navtactic_astar_ms"] / result[ref]
    result["ratio_sumolib"] = result["navtactic_length_ms"] / result["sumolib_ms"]
    return result


def format_bench(r: dict) -> str:
    lines = [
        f"{r['network']}: {r['junctions']} junctions, {r['edges']} edges, {r['arcs']} arcs; "
        f"load {r['load_s']:.2f} s, compile {r['compile_s']:.2f} s, landmarks {r['prepare_s']:.2f} s",
        f"{r['queries']} reachable pairs, mean per query:",
        f"  navtactic ALT (time)   {r['navtactic_ms']:.4f} ms  settled {r['settled_alt']:.0f}",
        f"  navtactic A* (time)    {r['navtactic_astar_ms']:.4f} ms  settled {r['settled_astar']:.0f}",
        f"  navtactic Dijkstra     {r['navtactic_dijkstra_ms']:.4f} ms  settled {r['settled_dijkstra']:.0f}",
        f"  navtactic ALT (length) {r['navtactic_length_ms']:.4f} ms",
    ]
    if "libsumo_dijkstra_ms" in r:
        lines += [
            f"  libsumo dijkstra       {r['libsumo_dijkstra_ms']:.4f} ms  "
            f"(ratio ALT {r['ratio_libsumo_dijkstra']:.3f}, A* {r['ratio_astar_libsumo_dijkstra']:.3f})",
            f"  libsumo astar          {r['libsumo_astar_ms']:.4f} ms  "
            f"(ratio ALT {r['ratio_libsumo_astar']:.3f}, A* {r['ratio_astar_libsumo_astar']:.3f}; "
            f"worse than optimal on {r['libsumo_astar_worse']} pairs, better on {r['libsumo_astar_better']})",
        ]
    lines.append(
        f"  sumolib (length)       {r['sumolib_ms']:.4f} ms on {r['sumolib_queries']} pairs "
        f"(ratio {r['ratio_sumolib']:.4f})"
    )
    lines.append(
        f"cost mismatches: {r['cost_mismatches']} (time vs libsumo dijkstra "
        f"{r.get('time_mismatches', 'n/a')}, length vs sumolib {r['length_mismatches']}, "
        f"between our algorithms {r['internal_mismatches']})"
    )
    return "\n".join(lines)
