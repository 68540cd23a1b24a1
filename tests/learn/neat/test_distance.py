"""The genomic distance compiled: numpy's sums and distances to the bit, and so the same runs."""

from __future__ import annotations

import numpy as np

from navtactic.learn.neat import genome_io
from navtactic.learn.neat.distance import numpy_distance, numpy_sum
from navtactic.learn.neat.genome import GridGenome
from tests.learn.neat.conftest import evolve, grid_run


def test_compiled_sum_is_numpys_to_the_bit():
    rng = np.random.default_rng(0)
    sizes = [*range(0, 300), *rng.integers(300, 3000, 200).tolist()]
    for n in sizes:
        x = np.abs(rng.standard_normal(n) * 10.0 ** rng.integers(-4, 5, n))
        assert numpy_sum(x, n) == x.sum(), n  # == : the same float, not a close one


def test_compiled_distance_is_the_numpy_distance_to_the_bit(grown):
    genomes, gc = grown
    values = []
    for a in genomes:
        for b in genomes:
            values.append(a.distance(b, gc))
            assert values[-1] == numpy_distance(a, b, gc)
    assert len(set(values)) > len(genomes)  # the pairs differ: the comparison is not of zeros


def test_a_run_with_the_compiled_distance_is_the_run_with_numpys(tmp_path, monkeypatch, world):
    """Five generations of neat-thesis (whose speciation asks for the distances pair by pair), compared
    generation by generation: curve (but its clock), the run's best genome and the last population."""

    def run(name: str) -> tuple:
        done = evolve(grid_run(world, tmp_path / name, seed=5), 5)
        curve = [{k: v for k, v in r.items() if k != "seconds"} for r in done.curve]
        population = [genome_io.genome_to_dict(g) for g in done.pop.population.values()]
        return curve, done.best_genome(), population

    compiled = run("compiled")
    monkeypatch.setattr(GridGenome, "distance", numpy_distance)
    numpy = run("numpy")
    assert compiled == numpy and len(compiled[0]) == 5
