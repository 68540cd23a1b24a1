"""Table 4.13 metrics on scripted policies whose answers are known independently."""

from __future__ import annotations

import numpy as np

from navtactic.grid.metrics import GridMetrics, evaluate, format_table, rollout
from navtactic.grid.world import bfs_distances


def oracle_policy(world):
    """Greedy on BFS distances to the plus: optimal on every grid."""
    dist = bfs_distances(world.spec, world.blocked, world.plus_mask).astype(np.float64)
    dist[dist < 0] = np.inf
    dist[world.plus_mask] = -1  # stepping onto the plus is best
    width = world.spec.width

    def act(obs):
        pos = obs[:, : world.spec.cells].argmax(1)
        static = obs[:, world.spec.cells :]
        # find each row's grid through its static layers
        keys = {k.tobytes(): i for i, k in enumerate(world._static[:, world.spec.cells :].astype(np.uint8))}
        g = np.array([keys[row.astype(np.uint8).tobytes()] for row in static])
        nbrs = np.stack([pos - width, pos + width, pos - 1, pos + 1], axis=1)
        return dist[g[:, None], nbrs].argmin(1)

    return act


def test_oracle_is_perfect(world):
    grids = np.random.default_rng(0).choice(len(world), 500, replace=False)
    m = evaluate(world, grids, oracle_policy(world))
    assert m == GridMetrics(
        grids=500, unsolved=0, solved_rate=1.0, times_more_steps=0, difference_steps=0, optimal_rate=1.0
    )


def brute_force_fixed_action(world, grid, action):
    """Walk one grid with one action, cell by cell, without the batched world."""
    pos, delta = int(world.player[grid]), [-6, 6, -1, 1][action]
    for step in range(1, 11):
        pos += delta
        if world.plus_mask[grid, pos]:
            return True, step
        if world.blocked[grid, pos]:
            return False, step
    return False, 10


def test_fixed_action_policies_match_brute_force(world):
    grids = np.arange(0, len(world), 7)
    opt = world.optimal_steps()
    for action in range(4):
        m = evaluate(world, grids, lambda obs, a=action: np.full(len(obs), a))
        results = [brute_force_fixed_action(world, g, action) for g in grids]
        solved = np.array([r[0] for r in results])
        steps = np.array([r[1] for r in results])
        extra = steps[solved] - opt[grids][solved]
        assert (extra == 0).all()  # a straight line to the plus is always a shortest path
        assert m.grids == len(grids)
        assert m.unsolved == int((~solved).sum())
        assert abs(m.solved_rate - solved.mean()) < 1e-12
        assert m.times_more_steps == 0 and m.difference_steps == 0 and m.optimal_rate == 1.0


def test_detours_are_counted(world):
    """Go the long way round: one extra pair of steps is two difference steps and one 'times more'."""
    # P at cell 14 (row 2, col 2), plus at cell 15 right of it, wall and minus far away
    g = int(
        np.flatnonzero(
            (world.player == 14) & (world.plus[:, 0] == 15) & (world.walls[:, 0] == 28) & (world.minus[:, 0] == 25)
        )[0]
    )
    script = iter([1, 3, 0])  # down, right, up: 3 steps where 1 suffices

    def act(obs):
        return np.array([next(script)])

    solved, steps = rollout(world, np.array([g]), act)
    assert solved[0] and steps[0] == 3
    script = iter([1, 3, 0])
    m = evaluate(world, np.array([g]), act)
    assert (m.unsolved, m.times_more_steps, m.difference_steps, m.optimal_rate) == (0, 1, 2, 0.0)


def grid_of(world, player, wall, minus, plus) -> int:
    return int(
        np.flatnonzero(
            (world.player == player)
            & (world.walls[:, 0] == wall)
            & (world.minus[:, 0] == minus)
            & (world.plus[:, 0] == plus)
        )[0]
    )


def test_every_table_4_13_figure_of_a_scripted_policy_on_five_grids(world):
    """Five grids, each played by a fixed move list; every figure worked out by hand.

    Cells are row-major on the 6x6 grid (7 is row 1, column 1). Moves: 0 up, 1 down, 2 left, 3 right.
    """
    cases = [  # (player, wall, minus, plus), moves, by hand: solved, steps, A*'s steps
        ((7, 28, 25, 8), [3], (True, 1, 1)),  # straight onto the plus
        ((14, 28, 25, 15), [1, 3, 0], (True, 3, 1)),  # down, right, up: 2 steps more than A*
        ((19, 9, 10, 22), [0, 3, 3, 2, 3, 3, 1], (True, 7, 3)),  # up, along row 2 with a step back, down: 4 more
        ((7, 8, 25, 28), [3], (False, 1, 6)),  # walks into the wall
        ((14, 9, 10, 27), [2, 3] * 5, (False, 10, 3)),  # back and forth until the 10-step limit
    ]
    grids = np.array([grid_of(world, *items) for items, _, _ in cases])
    assert world.optimal_steps()[grids].tolist() == [c[2][2] for c in cases]
    static = {
        world.observe(np.array([g]), world.player[[g]])[0, world.spec.cells :].tobytes(): i for i, g in enumerate(grids)
    }
    played = [0] * len(cases)

    def act(obs):
        rows = [static[row[world.spec.cells :].tobytes()] for row in obs]
        moves = [cases[i][1][played[i]] for i in rows]
        for i in rows:
            played[i] += 1
        return np.array(moves)

    solved, steps = rollout(world, grids, act)
    assert solved.tolist() == [c[2][0] for c in cases] and steps.tolist() == [c[2][1] for c in cases]
    played[:] = [0] * len(cases)
    m = evaluate(world, grids, act)
    # 3 of 5 solved; 2 of them with extra steps (2 + 4); 1 of the 3 solved grids in A*'s steps
    assert m == GridMetrics(
        grids=5, unsolved=2, solved_rate=0.6, times_more_steps=2, difference_steps=6, optimal_rate=1 / 3
    )


def test_no_grids_and_no_solved_grid_have_no_rates(world):
    empty = evaluate(world, np.zeros(0, dtype=np.int64), lambda obs: np.zeros(len(obs), dtype=np.int64))
    assert empty == GridMetrics(
        grids=0, unsolved=0, solved_rate=None, times_more_steps=0, difference_steps=0, optimal_rate=None
    )
    g = grid_of(world, 7, 8, 25, 28)  # the wall is right of the player: always right never solves
    stuck = evaluate(world, np.array([g]), lambda obs: np.full(len(obs), 3))
    assert (stuck.solved_rate, stuck.optimal_rate, stuck.unsolved) == (0.0, None, 1)
    table = format_table({"none": empty})
    assert "| Result value | — |" in table and "| Optimal steps | — |" in table


def test_format_table(world):
    m = GridMetrics(
        grids=2500, unsolved=38, solved_rate=0.9848, times_more_steps=12, difference_steps=26, optimal_rate=0.9952
    )
    table = format_table({"test": m})
    assert "| Result value | 98.48% |" in table and "| Optimal steps | 99.52% |" in table
    assert "| Unsolved grids | 38 |" in table
