"""The grid's NEAT rollout: the kernel plays as neat-python one grid at a time, the encodings, a known fitness."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.grid.neat_rollout import (
    Encoding,
    grid_fitness,
    grid_rollout,
    max_returns,
    numpy_rollout,
    reference_rollout,
)
from navtactic.grid.world import REWARD_HIT, REWARD_PLUS, REWARD_STEP, GridSpec, GridWorld
from navtactic.learn.neat.evaluator import compile_genome, compile_parts
from tests.learn.neat.conftest import neat_python_view, random_population


@pytest.mark.parametrize("encoding", ["thesis", "items", "ego"])
def test_batched_rollout_equals_one_grid_at_a_time(world, encoding):
    enc = Encoding(world, encoding)
    config, genomes = random_population(enc.num_inputs, seed=5, size=12, generations=6)
    config.genome_config.activation_options = ["relu"]
    grids = np.arange(3, len(world), 701)
    for g in genomes[:4]:
        ours, solved = grid_rollout(compile_genome(g, config.genome_config), enc, grids)
        ref, ref_solved, _ = reference_rollout(neat_python_view(g), config, enc, grids)
        np.testing.assert_array_equal(ours, ref)
        np.testing.assert_array_equal(solved, ref_solved)


@pytest.mark.parametrize("encoding", Encoding.NAMES)
def test_kernel_rollout_equals_numpy_rollout_with_both_rewards(world_of, encoding):
    for reward in ("thesis", "steps"):
        world = world_of(GridSpec(reward=reward))
        enc = Encoding(world, encoding)
        config, genomes = random_population(enc.num_inputs, seed=9, size=12, generations=6)
        grids = np.arange(1, len(world), 211)
        for g in genomes[:6]:
            net = compile_genome(g, config.genome_config)
            ours, solved = grid_rollout(net, enc, grids)
            ref, ref_solved = numpy_rollout(net, enc, grids)
            np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
            np.testing.assert_array_equal(solved, ref_solved)


def test_ego_encoding_sees_the_grid_from_the_player(world):
    enc = Encoding(world, "ego")
    assert enc.num_inputs == 144
    per_layer = enc.num_inputs // 3
    w = world.spec.width
    for g in range(0, len(world), 1009):
        x = enc.inputs(np.array([g]), world.player[g : g + 1])[0].reshape(3, per_layer)
        pr, pc = divmod(int(world.player[g]), w)
        for layer, cells in enumerate([world.walls[g], world.minus[g], world.plus[g]]):
            (cell,) = cells
            dr, dc = cell // w - pr, cell % w - pc
            k = (dr + 3) * 7 + (dc + 3)
            k -= k > 24  # the centre (the player's own cell) is left out
            assert x[layer, k] == 1.0
        # the wall layer also holds the border cells in the window; minus and plus one cell each
        border = [
            (r, c)
            for r in range(world.spec.height)
            for c in range(w)
            if r in (0, world.spec.height - 1) or c in (0, w - 1)
        ]
        in_window = sum(abs(r - pr) <= 3 and abs(c - pc) <= 3 for r, c in border)
        assert x[0].sum() == in_window + 1 and x[1].sum() == 1 and x[2].sum() == 1


def walk_right(world: GridWorld, grid: int) -> float:
    """Return of always moving right, walked cell by cell without the world's step function."""
    cell, total = int(world.player[grid]), 0.0
    for _ in range(world.spec.max_steps):
        cell += 1
        if world.plus_mask[grid, cell]:
            return total + REWARD_PLUS
        if world.wall_mask[grid, cell] or world.minus_mask[grid, cell]:
            return total + REWARD_HIT
        total += REWARD_STEP
    return total


def test_fitness_of_a_genome_that_always_goes_right(world):
    enc = Encoding(world)
    # no links; the 'right' output (3) has bias 1, the others 0: argmax is always 'right'
    nodes = {k: (1.0 if k == 3 else 0.0, 1.0, "relu", "sum") for k in range(4)}
    net = compile_parts(enc.num_inputs, [0, 1, 2, 3], nodes, [])
    grids = np.arange(0, len(world), 13)
    expected = [walk_right(world, int(g)) for g in grids]
    best = [REWARD_PLUS + REWARD_STEP * (world.optimal_steps()[g] - 1) for g in grids]
    fitness, solved = grid_fitness(net, enc, grids, max_returns(world, grids))
    assert fitness == pytest.approx(sum(expected) / sum(best), abs=1e-12)
    assert solved == pytest.approx(np.mean([e > 0 for e in expected]))
    assert 0 < solved < 0.5  # going right alone solves only the grids with the plus to the right
