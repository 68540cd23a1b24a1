"""The grid world: enumeration counts, encoding layout, rewards, termination, splits, the transition table."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.grid.world import GridSpec, GridWorld, bfs_distances


def test_thesis_counts(world):
    assert world.placements == 16 * 15 * 14 * 13 == 43_680
    assert world.dropped == 208
    assert len(world) == 43_472


def test_grids_are_unique_and_items_distinct(world):
    keys = np.stack([world.player, world.walls[:, 0], world.minus[:, 0], world.plus[:, 0]], axis=1)
    assert len(np.unique(keys, axis=0)) == len(world)
    assert (np.sort(keys, axis=1)[:, 1:] != np.sort(keys, axis=1)[:, :-1]).all()
    inner = {r * 6 + c for r in range(1, 5) for c in range(1, 5)}
    assert set(np.unique(keys)) <= inner


def test_dropped_grids_are_exactly_corner_enclosures():
    """The 208 dropped grids: player or plus in a corner, its two neighbours the wall and the minus."""
    spec = GridSpec()
    corners = {7: (8, 13), 10: (9, 16), 25: (19, 26), 28: (22, 27)}
    expected = 0
    inner = [r * 6 + c for r in range(1, 5) for c in range(1, 5)]
    import itertools

    for p, w, m, q in itertools.permutations(inner, 4):
        enclosed = any(x in corners and {w, m} == set(corners[x]) for x in (p, q))
        expected += enclosed
    assert expected == 208
    assert GridWorld(spec).dropped == expected


def test_deterministic_order():
    a, b = GridWorld(), GridWorld()
    assert (a.player == b.player).all() and (a.plus == b.plus).all() and (a.walls == b.walls).all()


def test_encoding_of_a_hand_made_grid(world):
    # P at row 1 col 1, wall at row 2 col 3, minus at row 4 col 4, plus at row 3 col 1
    p, w, m, q = 7, 15, 28, 19
    g = int(
        np.flatnonzero(
            (world.player == p) & (world.walls[:, 0] == w) & (world.minus[:, 0] == m) & (world.plus[:, 0] == q)
        )[0]
    )
    obs = world.observe(np.array([g]), np.array([p]))[0]
    assert obs.shape == (144,) and obs.dtype == np.float32
    layers = obs.reshape(4, 6, 6)
    expected_walls = np.ones((6, 6))
    expected_walls[1:5, 1:5] = 0
    expected_walls[2, 3] = 1
    assert layers[0].sum() == 1 and layers[0][1, 1] == 1
    assert (layers[1] == expected_walls).all() and layers[1].sum() == 21
    assert layers[2].sum() == 1 and layers[2][4, 4] == 1
    assert layers[3].sum() == 1 and layers[3][3, 1] == 1
    assert world.render(g) == "######\n#P...#\n#..#.#\n#+...#\n#...-#\n######"


def _grid_of(world, p, w, m, q):
    return int(
        np.flatnonzero(
            (world.player == p) & (world.walls[:, 0] == w) & (world.minus[:, 0] == m) & (world.plus[:, 0] == q)
        )[0]
    )


def test_rewards_and_termination(world):
    g = _grid_of(world, 8, 10, 20, 9)  # P row 1 col 2; wall right of plus; plus right of P
    gs = np.array([g] * 4)
    pos = np.full(4, 8)
    new, r, term, trunc, plus = world.step(gs, pos, np.array([0, 1, 2, 3]), np.zeros(4, dtype=np.int64))
    assert list(new) == [2, 14, 7, 9]
    assert list(r) == [-10.0, -1.0, -1.0, 10.0]  # up: border wall; right: plus
    assert list(term) == [True, False, False, True]
    assert list(plus) == [False, False, False, True]
    assert not trunc.any()
    # the step limit: the 10th move without an item is truncated, not terminated
    _, r, term, trunc, _ = world.step(gs[:1], np.array([14]), np.array([2]), np.array([9]))
    assert r[0] == -1.0 and not term[0] and trunc[0]
    # minus item
    g2 = _grid_of(world, 8, 10, 9, 28)
    _, r, term, _, plus = world.step(np.array([g2]), np.array([8]), np.array([3]), np.array([0]))
    assert r[0] == -10.0 and term[0] and not plus[0]


def test_alternative_reward():
    w = GridWorld(GridSpec(reward="steps"))
    g = _grid_of(w, 8, 10, 20, 9)
    _, r, _, _, _ = w.step(np.array([g, g]), np.array([8, 8]), np.array([3, 3]), np.array([0, 3]))
    assert list(r) == [10.0, 7.0]  # 11 - steps


def test_bigger_grid_and_more_items():
    spec = GridSpec(height=5, width=5, walls=2, minus=1, plus=2)
    w = GridWorld(spec)
    assert w.placements == 9 * 28 * 6 * 10
    assert len(w) + w.dropped == w.placements and w.dropped > 0
    assert w.observe(np.array([0]), w.player[:1]).shape == (1, 4 * 25)
    dist = bfs_distances(spec, w.blocked, w.plus_mask)
    assert (w.optimal_steps() == dist[np.arange(len(w)), w.player]).all()
    with pytest.raises(NavtacticError, match="more than"):
        GridWorld(GridSpec(height=8, width=8, walls=3, minus=2))


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(height=2, width=6),
        dict(walls=-1),
        dict(plus=0),
        dict(height=3, width=3),
        dict(max_steps=0),
        dict(reward="nope"),
    ],
)
def test_impossible_specs(kwargs):
    with pytest.raises(NavtacticError):
        GridSpec(**kwargs)


def test_split(world):
    train, test = world.split(7500, 2500, seed=3)
    assert len(train) == 7500 and len(test) == 2500
    assert not set(train) & set(test)
    again, _ = world.split(7500, 2500, seed=3)
    assert (again == train).all()
    other, _ = world.split(7500, 2500, seed=4)
    assert (other != train).any()
    train_all, _ = world.split(len(world), 0)
    assert len(train_all) == len(world)
    with pytest.raises(NavtacticError):
        world.split(40_000, 5_000)


def test_transition_table_agrees_with_step(world):
    nxt, reward, terminal = world.transitions()
    assert nxt.shape == reward.shape == terminal.shape == (len(world), 4)
    grids = np.repeat(np.arange(len(world)), 4)
    actions = np.tile(np.arange(4), len(world))
    pos, r, term, _, _ = world.step(grids, world.player[grids], actions, np.zeros(len(grids), dtype=np.int64))
    assert (reward.ravel() == r).all() and (terminal.ravel() == term).all()
    live = ~term
    following = nxt.ravel()[live]
    assert (following >= 0).all() and (nxt.ravel()[term] == -1).all()
    assert (world.player[following] == pos[live]).all()
    for items in (world.walls, world.minus, world.plus):
        assert (items[following] == items[grids[live]]).all()
