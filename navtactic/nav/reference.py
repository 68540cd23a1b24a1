"""SUMO's own routers as references: libsumo findRoute (in a child process) and sumolib getShortestPath.

libsumo allows one simulation per process, so :func:`libsumo_routes` runs each query batch in a fresh
``python -m navtactic.nav.reference`` child and reads its answers back from a JSON file.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, cast

from navtactic.errors import NavtacticError

if TYPE_CHECKING:
    import sumolib

T = TypeVar("T")

# The options under which SUMO's time costs equal ours: no penalty for minor links or turnarounds.
PARITY_OPTIONS = ["--weights.minor-penalty", "0", "--weights.turnaround-penalty", "0"]


def sumo_args(net: str | Path, algorithm: str) -> list[str]:
    return [
        "sumo",
        "-n",
        str(net),
        "--routing-algorithm",
        algorithm,
        *PARITY_OPTIONS,
        "--no-step-log",
        "true",
        "--no-warnings",
        "true",
        "--begin",
        "0",
    ]


# Timing rule shared by navtactic and the references: the best of up to TIMING_PASSES passes over all
# pairs, stopping early once TIMING_BUDGET_S has been spent (so slow references run once). A pass of
# 1000 micro-second queries lasts a few ms, so one preemption on a busy machine would otherwise double it.
TIMING_PASSES = 5
TIMING_BUDGET_S = 1.0


def best_of(
    fn: Callable[[], T], passes: int = TIMING_PASSES, budget_s: float = TIMING_BUDGET_S
) -> tuple[T, float, int]:
    """Run ``fn`` up to ``passes`` times (garbage collector paused): (last result, best seconds, passes)."""
    import gc

    best = float("inf")
    spent = 0.0
    done = 0
    out: T | None = None
    while done < passes and (done == 0 or spent < budget_s):
        enabled = gc.isenabled()
        gc.disable()
        try:
            t0 = time.perf_counter()
            out = fn()
            elapsed = time.perf_counter() - t0
        finally:
            if enabled:
                gc.enable()
        best = min(best, elapsed)
        spent += elapsed
        done += 1
    return cast(T, out), best, done  # at least one pass runs when passes >= 1


def _child(job_path: str) -> None:
    """Run inside the child: start SUMO, route every pair, write costs and the mean time per query."""
    import libsumo

    job = json.loads(Path(job_path).read_text(encoding="utf-8"))
    libsumo.start(sumo_args(job["net"], job["algorithm"]))
    pairs = job["pairs"]
    vtype = job.get("vtype", "DEFAULT_VEHTYPE")
    for a, b in pairs[:5]:  # warm-up: first queries build the router
        libsumo.simulation.findRoute(a, b, vtype)
    find = libsumo.simulation.findRoute
    stages, elapsed, passes = best_of(lambda: [find(a, b, vtype) for a, b in pairs])
    out = {
        "costs": [s.cost if s.edges else None for s in stages],
        "edges": [list(s.edges) for s in stages],
        "lengths": [s.length for s in stages],
        "seconds": elapsed,
        "passes": passes,
        "max_speed": libsumo.vehicletype.getMaxSpeed(vtype),
    }
    libsumo.close()
    Path(job["out"]).write_text(json.dumps(out), encoding="utf-8")


def libsumo_routes(
    net: str | Path, pairs: list[tuple[str, str]], algorithm: str = "dijkstra", timeout: float = 600.0
) -> dict:
    """Route ``pairs`` with libsumo's ``algorithm`` in a child process: costs (None: no route) and timing."""
    with tempfile.TemporaryDirectory(prefix="navtactic-ref-") as tmp:
        job = Path(tmp) / "job.json"
        out = Path(tmp) / "out.json"
        job.write_text(
            json.dumps({"net": str(net), "algorithm": algorithm, "pairs": pairs, "out": str(out)}),
            encoding="utf-8",
        )
        proc = subprocess.run(
            [sys.executable, "-m", "navtactic.nav.reference", str(job)],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if proc.returncode != 0 or not out.exists():
            tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            raise NavtacticError(f"libsumo reference run failed: {tail}")
        return json.loads(out.read_text(encoding="utf-8"))


def sumolib_net(path: str | Path) -> sumolib.net.Net:
    """sumolib's view of a network for reference routing: internal lanes on, routing cache off."""
    from navtactic.nav.networks import read_sumolib_net

    return read_sumolib_net(Path(path), with_internal=True)


def sumolib_routes(net: sumolib.net.Net, pairs: list[tuple[str, str]], vclass: str = "passenger") -> dict[str, Any]:
    """Route ``pairs`` by length with sumolib's getShortestPath (first and last edge in full)."""

    def run() -> list[float | None]:
        costs: list[float | None] = []
        for a, b in pairs:
            path, cost = net.getShortestPath(net.getEdge(a), net.getEdge(b), vClass=vclass, withInternal=True)
            costs.append(cost if path is not None else None)
        return costs

    costs, seconds, passes = best_of(run)
    return {"costs": costs, "seconds": seconds, "passes": passes}


if __name__ == "__main__":
    _child(sys.argv[1])
