"""The grid rollout of a compiled NEAT network in one numba kernel.

Every training grid is played to its end, one state at a time, with the network evaluated node by
node in neat-python's order (the input part of each node from the encoding's few weight rows, the
rest from the links of earlier nodes). States are grid indices: the world's transition table gives
the next grid, the reward and the end of an episode, so a step is two table reads. This replaces a
loop of numpy calls per step and per layer, whose overhead dominated once genomes had hidden nodes.
Episodes run in lanes (:data:`LANES` at a time), so that a node's links are read once for all of them; each
lane sums in the same order as a single episode would, so the returns do not depend on the lanes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from navtactic.learn.neat.evaluator import ACTIVATION_CODES  # noqa: F401  (the codes _activate reads)

_SELU_LAMBDA = 1.0507009873554804934193349852946
_SELU_ALPHA = 1.6732632423543772848170429916717


@njit(cache=True, inline="always")
def _clip(z: float, lo: float, hi: float) -> float:
    return min(max(z, lo), hi)


@njit(cache=True, inline="always")
def _activate(code: int, z: float) -> float:  # noqa: C901 - one branch per activation
    if code == 4:
        return z if z > 0.0 else 0.0
    if code == 9:
        return z
    if code == 0:
        return 1.0 / (1.0 + math.exp(-_clip(5.0 * z, -60.0, 60.0)))
    if code == 1:
        return math.tanh(_clip(2.5 * z, -60.0, 60.0))
    if code == 2:
        return math.sin(_clip(5.0 * z, -60.0, 60.0))
    if code == 3:
        c = _clip(z, -3.4, 3.4)
        return math.exp(-5.0 * c * c)
    if code == 5:
        return z if z > 0.0 else math.exp(min(z, 0.0)) - 1.0
    if code == 6:
        return z if z > 0.0 else 0.005 * z
    if code == 7:
        return _SELU_LAMBDA * z if z > 0.0 else _SELU_LAMBDA * _SELU_ALPHA * (math.exp(min(z, 0.0)) - 1.0)
    if code == 8:
        return 0.2 * math.log(1.0 + math.exp(_clip(5.0 * z, -60.0, 60.0)))
    if code == 10:
        return _clip(z, -1.0, 1.0)
    if code == 11:
        return 1.0 / z if z != 0.0 else 0.0
    if code == 12:
        return math.log(max(z, 1e-7))
    if code == 13:
        return math.exp(_clip(z, -60.0, 60.0))
    if code == 14:
        return abs(z)
    if code == 15:
        return max(0.0, 1.0 - abs(z))
    if code == 16:
        return z * z
    return z * z * z


LANES = 8
"""Episodes played side by side: each node is evaluated for all of them at once (its links' weights read once,
the arithmetic in SIMD lanes); an episode that ends hands its lane to the next grid. 8 measured fastest (4 and
16 slower)."""


@njit(cache=True)
def rollout_kernel(
    starts,
    static,
    player,
    item_rows,
    item_cells,
    item_layer,
    item_index,
    cell_of,
    bias,
    response,
    act,
    indptr,
    src,
    weights,
    outputs,
    nxt,
    reward,
    plus_pays_steps,
    max_steps,
) -> tuple[np.ndarray, np.ndarray]:
    """Play every grid of ``starts`` greedily; (return, reached plus) per grid.

    The input part of node ``j`` in a state of episode ``i`` is ``static[i, j] + player[cell, j]``
    (``static`` may have a single row for all episodes) plus, for every item ``k`` of the grid,
    ``item_rows[item_index[cell, item_layer[k], item_cells[i, k]], j]`` (the egocentric encoding;
    ``item_cells`` has no columns for the others), with ``cell`` the player's cell in that state.
    ``indptr/src/weights`` are each node's links from earlier nodes.
    """
    n = starts.shape[0]
    n_nodes = bias.shape[0]
    n_items = item_cells.shape[1]
    shared = static.shape[0] == 1
    returns = np.zeros(n)
    solved = np.zeros(n, dtype=np.bool_)
    values = np.zeros((n_nodes, LANES))
    inputs = np.zeros((LANES, n_nodes))
    z = np.zeros(LANES)
    live = min(LANES, n)  # the first episodes fill the lanes; the lanes left over stay empty (-1)
    episode = np.full(LANES, -1, dtype=np.int64)
    episode[:live] = np.arange(live)
    state = np.zeros(LANES, dtype=np.int64)
    state[:live] = starts[:live]
    steps = np.ones(LANES, dtype=np.int64)
    totals = np.zeros(LANES)
    queued = live
    while live > 0:
        for lane in range(LANES):
            i = episode[lane]
            if i < 0:
                continue
            cell = cell_of[state[lane]]
            si = 0 if shared else i
            for j in range(n_nodes):
                inputs[lane, j] = static[si, j] + player[cell, j]
            for k in range(n_items):
                row = item_index[cell, item_layer[k], item_cells[i, k]]
                for j in range(n_nodes):
                    inputs[lane, j] += item_rows[row, j]
        for j in range(n_nodes):
            for lane in range(LANES):
                z[lane] = inputs[lane, j]
            for e in range(indptr[j], indptr[j + 1]):
                w = weights[e]
                sj = src[e]
                for lane in range(LANES):
                    z[lane] += values[sj, lane] * w
            b = bias[j]
            rs = response[j]
            code = act[j]
            for lane in range(LANES):
                values[j, lane] = _activate(code, b + rs * z[lane])
        for lane in range(LANES):
            i = episode[lane]
            if i < 0:
                continue
            a = 0
            best = values[outputs[0], lane]
            for o in range(1, outputs.shape[0]):
                if values[outputs[o], lane] > best:
                    best = values[outputs[o], lane]
                    a = o
            s = state[lane]
            r = reward[s, a]
            nx = nxt[s, a]
            step = steps[lane]
            if nx < 0 and r > 0.0:  # the plus
                totals[lane] += (11.0 - step) if plus_pays_steps else r
                solved[i] = True
                done = True
            else:
                totals[lane] += r
                done = nx < 0 or step >= max_steps  # a wall or a minus, or out of steps
            if done:
                returns[i] = totals[lane]
                totals[lane] = 0.0
                if queued < n:
                    episode[lane] = queued
                    state[lane] = starts[queued]
                    steps[lane] = 1
                    queued += 1
                else:
                    episode[lane] = -1
                    live -= 1
            else:
                state[lane] = nx
                steps[lane] = step + 1
    return returns, solved
