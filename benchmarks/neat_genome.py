"""Seconds per generation of the grid's NEAT, two implementations of one part side by side.

--compare genes: gene objects (ObjectGenome) against link arrays (GridGenome), --algo neat.
--compare distance: the genomic distance in numpy against the compiled one (navtactic.learn.neat.distance),
  --algo neat-thesis (the thesis's configuration, whose speciation calls the distance pair by pair).
Both sides of a comparison evolve the same run (seed 0: the same populations generation by generation,
tests/learn/neat/test_genome.py and test_distance.py; the report checks the curves agree); each side runs
in its own process, both at once (one core each), evolves WARM generations, then times MEASURED more and
splits them into compilation, the rollout kernel, reproduction and speciation. Writes
results/neat-<compare>.json and .md. Run from the project root, beside nothing else:

    python benchmarks/neat_genome.py --compare distance     # 60 + 30 generations
    python benchmarks/neat_genome.py --compare genes
    python benchmarks/neat_genome.py --side arrays          # one side, in this process, printed
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMPARISONS = {
    "genes": ("neat", "objects", "arrays"),
    "distance": ("neat-thesis", "numpy-distance", "compiled-distance"),
}
"""Each comparison's learner, its former side and its current side."""


def side(kind: str, warm: int, measured: int) -> dict:
    import navtactic.learn.neat.config as cfg
    import navtactic.learn.neat.core as core
    import navtactic.learn.neat.genome as genome
    from navtactic.grid.job import GridTrainJob
    from navtactic.grid.level import GRID
    from navtactic.grid.neat import grid_evolution
    from navtactic.grid.world import GridWorld
    from navtactic.learn.neat.distance import numpy_distance

    algo = next(a for a, *sides in COMPARISONS.values() if kind in sides)
    if kind == "objects":
        cfg.GENOME_TYPE = type("GridGenome", (genome.ObjectGenome,), {})
    if kind == "numpy-distance":
        genome.GridGenome.distance = numpy_distance
    out = Path(tempfile.mkdtemp(prefix=f"neat-genome-{kind}-"))
    job = GridTrainJob(
        algo=algo,
        seed=0,
        out=out,
        progress=False,
        options={"workers": 1, "generations": 10**6, "checkpoint_every": 10**6},
    )
    world = GridWorld(job.spec)
    split = world.split(job.train_grids, job.test_grids, job.split_seed)
    run = grid_evolution(job, world, *split, GRID.learner(job.algo).options)
    parts: dict[str, float] = {}

    def timed(obj, name: str, label: str) -> None:
        f = getattr(obj, name)

        def g(*a, **k):
            t = time.perf_counter()
            r = f(*a, **k)
            parts[label] = parts.get(label, 0.0) + time.perf_counter() - t
            return r

        setattr(obj, name, g)

    timed(core, "compile_genome", "compile")
    timed(run.task, "fitness", "kernel")
    timed(run.pop.reproduction, "reproduce", "reproduce")
    timed(run.pop.species, "speciate", "speciate")
    try:
        for _ in range(warm):
            run.step()
        parts.clear()
        start = time.perf_counter()
        for _ in range(measured):
            run.step()
        total = time.perf_counter() - start
    finally:
        run.close()
        shutil.rmtree(out, ignore_errors=True)
    last = run.curve[-1]
    return {
        "side": kind,
        "algo": algo,
        "seconds_per_generation": round(total / measured, 3),
        **{k: round(v / measured, 3) for k, v in parts.items()},
        "generation": len(run.curve),
        "test_result": last["solved_rate"],
        "best_nodes": last["nodes"],
        "best_links": last["links"],
        "curve": [{k: v for k, v in r.items() if k != "seconds"} for r in run.curve],
    }


def measure(compare: str, warm: int, measured: int) -> dict:
    from navtactic.batch.store import machine

    _, *kinds = COMPARISONS[compare]
    procs = [
        subprocess.Popen(
            [sys.executable, __file__, "--side", k, "--warm", str(warm), "--measured", str(measured)],
            stdout=subprocess.PIPE,
            text=True,
        )
        for k in kinds
    ]
    rows = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    same = rows[0]["curve"] == rows[1]["curve"]
    for r in rows:
        del r["curve"]
    return {
        "compare": compare,
        "warm": warm,
        "measured": measured,
        "sides": rows,
        "same_run": same,
        "speedup": round(rows[0]["seconds_per_generation"] / rows[1]["seconds_per_generation"], 2),
        "environment": {**machine(), "python": platform.python_version()},
        "command": f"python benchmarks/neat_genome.py --compare {compare} --warm {warm} --measured {measured}",
    }


def report(data: dict) -> str:
    parts = ("compile", "kernel", "reproduce", "speciate")
    head = "| side | learner | seconds a generation | " + " | ".join(parts) + " | test result at the end |"
    env = data["environment"]
    lines = [
        f"# NEAT on the grid: {data['compare']}, seconds a generation",
        "",
        f"Measured by `{data['command']}` ({env['cpu']}, {env['cpus']} CPUs, Python {env['python']}); every",
        "figure below is computed from",
        f"`results/neat-{data['compare']}.json`, which that command wrote. Each side ran in its own process,",
        f"both at once, {data['warm']} generations untimed, then {data['measured']} timed (seed 0).",
        "",
        head,
        "|" + "---|" * (len(parts) + 4),
    ]
    for r in data["sides"]:
        lines.append(
            f"| {r['side']} | {r['algo']} | {r['seconds_per_generation']:.3f} | "
            + " | ".join(f"{r.get(p, 0.0):.3f}" for p in parts)
            + f" | {100 * r['test_result']:.2f}% (generation {r['generation']}) |"
        )
    lines += [
        "",
        f"Speed-up of a generation: **{data['speedup']:.2f}x**. The two sides evolved the same run "
        f"(every curve row but its seconds equal): **{'yes' if data['same_run'] else 'no'}**.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    from navtactic.artifacts import measured_report

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--compare", choices=tuple(COMPARISONS), default="distance")
    ap.add_argument("--warm", type=int, default=60)
    ap.add_argument("--measured", type=int, default=30)
    ap.add_argument("--side", choices=tuple(k for _, *ks in COMPARISONS.values() for k in ks), default=None)
    ap.add_argument("--results", default="results")
    ap.add_argument("--report-only", action="store_true", help="rebuild the report from the JSON, run nothing")
    args = ap.parse_args()
    if args.side:
        print(json.dumps(side(args.side, args.warm, args.measured)))
        return
    path = measured_report(
        args.results,
        f"neat-{args.compare}",
        lambda: measure(args.compare, args.warm, args.measured),
        report,
        args.report_only,
    )
    print(path.read_text())


if __name__ == "__main__":
    main()
