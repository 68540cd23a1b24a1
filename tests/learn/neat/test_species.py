"""Speciation: the distance matrix gives each pair's genome distance, and the same species."""

from __future__ import annotations

import pytest

from navtactic.learn.neat.species import DistanceMatrix
from tests.learn.neat.conftest import evolve, grid_run


def test_distance_matrix_equals_genome_distance(grown):
    genomes, gc = grown
    d = DistanceMatrix(genomes + genomes[:3], gc)
    for a in genomes:
        for b in genomes:
            assert d(a, b) == pytest.approx(a.distance(b, gc), rel=1e-12, abs=1e-12)


def test_matrix_distances_speciate_as_genome_distances_do(tmp_path, monkeypatch, world):
    rows = []
    real_row = DistanceMatrix.row
    monkeypatch.setattr(DistanceMatrix, "row", lambda self, i: rows.append(i) or real_row(self, i))
    species = {}
    for flag in ("false", "true"):
        sets = ["NEAT.pop_size=24", f"DynamicSpeciesSet.matrix_distances={flag}"]
        run = evolve(grid_run(world, tmp_path / flag, neat_set=sets), 4)
        species[flag] = [r["species"] for r in run.curve]
        assert bool(rows) == (flag == "true")  # the matrix is used exactly when asked for
    assert species["true"] == species["false"] and len(set(species["true"])) > 1
