"""Seconds per generation of the grid's NEAT with gene objects (ObjectGenome) against link arrays (GridGenome).

Both genome classes evolve the same run (--algo neat, seed 0: the same populations generation by generation,
tests/test_neat_genome.py); each side runs in its own process, both at once (one core each), evolves WARM
generations, then times MEASURED more and splits them into compilation, the rollout kernel, reproduction and
speciation. Run from the project root:

    python benchmarks/neat_genome.py                  # 60 + 30 generations
    python benchmarks/neat_genome.py --side arrays    # one side, in this process
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def side(kind: str, warm: int, measured: int) -> dict:
    import navtactic.learn.neat.config as cfg
    import navtactic.learn.neat.core as core
    from navtactic.grid.job import GridTrainJob
    from navtactic.grid.neat import grid_evolution
    from navtactic.grid.world import GridWorld

    cfg.GENOME_TYPE = cfg.GridGenome if kind == "arrays" else type("GridGenome", (cfg.ObjectGenome,), {})
    out = Path(tempfile.mkdtemp(prefix=f"neat-genome-{kind}-"))
    job = GridTrainJob(algo="neat", seed=0, out=out, progress=False,
                       options={"workers": 1, "generations": 10**6, "checkpoint_every": 10**6})
    world = GridWorld(job.spec)
    run = grid_evolution(job, world, *world.split(job.train_grids, job.test_grids, job.split_seed))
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
    return {"genes": kind, "seconds_per_generation": round(total / measured, 3),
            **{k: round(v / measured, 3) for k, v in parts.items()}, "generation": len(run.curve),
            "test_result": last["solved_rate"], "best_nodes": last["nodes"], "best_links": last["links"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--warm", type=int, default=60)
    ap.add_argument("--measured", type=int, default=30)
    ap.add_argument("--side", choices=("objects", "arrays"), default=None)
    args = ap.parse_args()
    if args.side:
        print(json.dumps(side(args.side, args.warm, args.measured)))
        return
    procs = [subprocess.Popen([sys.executable, __file__, "--side", k, "--warm", str(args.warm), "--measured",
                               str(args.measured)], stdout=subprocess.PIPE, text=True) for k in ("objects", "arrays")]
    rows = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    for r in rows:
        print(json.dumps(r))
    print(f"speed-up {rows[0]['seconds_per_generation'] / rows[1]['seconds_per_generation']:.2f}x; "
          f"same run: {rows[0]['test_result'] == rows[1]['test_result']}")


if __name__ == "__main__":
    main()
