"""Benchmark of the batched NEAT evaluator against a loop over neat-python's FeedForwardNetwork.activate.

Both sides play the same genomes on the same grids with the same world. The loop side is
:func:`~navtactic.grid.neat_rollout.reference_rollout`, how the thesis evaluated (Algorithm 2):
one grid, one step, one ``activate`` at a time. ``max_abs_diff`` is
the largest difference between the two sides' network outputs over every state the loop visited;
the returns and the solved grids of both sides must agree exactly (``returns_equal``).
"""

from __future__ import annotations

import random
import time

import neat
import numpy as np

from navtactic.grid.neat import grid_config_path
from navtactic.grid.neat_rollout import Encoding, grid_rollout, reference_rollout
from navtactic.grid.world import GridWorld
from navtactic.learn.neat.config import load_config
from navtactic.learn.neat.evaluator import compile_genome
from navtactic.learn.runscope import RunRandom


def evolved_population(config: neat.Config, genomes: int, seed: int, generations: int = 6) -> list:
    """A population grown for a few generations under random fitness: hidden nodes, disabled links.

    Its random numbers come from ``seed`` alone (the run's own states; the process's are untouched)."""
    config.genome_config.rng = np.random.default_rng(seed)
    with RunRandom(seed).active():
        pop = neat.Population(config)
        for _ in range(generations):
            for g in pop.population.values():
                g.fitness = random.random()
            pop.population = pop.reproduction.reproduce(config, pop.species, config.pop_size, pop.generation)
            pop.species.speciate(config, pop.population, pop.generation)
            pop.generation += 1
    return sorted(pop.population.values(), key=lambda g: g.key)[:genomes]


def neat_eval_benchmark(genomes: int = 10, grids: int = 2500, seed: int = 0, encoding: str = "thesis") -> dict:
    world = GridWorld()
    enc = Encoding(world, encoding)
    config = load_config(grid_config_path(), enc.num_inputs, {"NEAT": {"pop_size": str(max(genomes, 10))}})
    population = evolved_population(config, genomes, seed)
    idx = np.sort(np.random.default_rng(seed).choice(len(world), size=min(grids, len(world)), replace=False))
    grid_rollout(compile_genome(population[0], config.genome_config), enc, idx)  # loads the kernel
    batched_s = float("inf")
    for _ in range(3):  # the batched side takes milliseconds: its best of three (the loop runs once, for seconds)
        t = time.perf_counter()
        batched = [grid_rollout(compile_genome(g, config.genome_config), enc, idx) for g in population]
        batched_s = min(batched_s, time.perf_counter() - t)
    t = time.perf_counter()
    loops = [reference_rollout(g, config, enc, idx) for g in population]
    loop_s = time.perf_counter() - t
    max_diff, returns_equal = 0.0, True
    for g, (ours_returns, ours_solved), (ref, ref_solved, visited) in zip(population, batched, loops, strict=True):
        returns_equal &= bool(np.array_equal(ours_returns, ref) and np.array_equal(ours_solved, ref_solved))
        net = compile_genome(g, config.genome_config)
        gi = np.array([v[0] for v in visited])
        pos = np.array([v[1] for v in visited])
        ours = net.forward(enc.parts(net.input_weights, gi)(np.arange(len(gi)), pos))
        max_diff = max(max_diff, float(np.abs(ours - np.array([v[2] for v in visited])).max()))
    hidden = [sum(1 for k in g.nodes if k > 3) for g in population]
    disabled = [sum(1 for c in g.connections.values() if not c.enabled) for g in population]
    return {
        "genomes": len(population),
        "grids": len(idx),
        "states": sum(len(v) for _, _, v in loops),
        "batched_s": round(batched_s, 4),
        "loop_s": round(loop_s, 3),
        "speedup": round(loop_s / batched_s, 1),
        "max_abs_diff": max_diff,
        "returns_equal": returns_equal,
        "hidden_nodes_max": max(hidden),
        "disabled_links_max": max(disabled),
        "encoding": encoding,
    }
