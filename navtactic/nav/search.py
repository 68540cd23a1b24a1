"""Exact shortest paths over the compiled road graph: Dijkstra, A* and ALT with numba inner loops.

All three settle nodes in order of ``g + h`` with an admissible, consistent ``h``, so all three return
a cost-optimal route. A* uses ``c * |end(v) - end(t)|`` where ``c`` is the smallest ratio of arc cost
to the straight-line distance it covers (computed from the graph, so it is admissible for any metric;
for ``length`` it is about 1, for ``time`` about 1 / the network's top speed). ALT adds landmark
lower bounds (Goldberg & Harrelson 2005). Closures only remove nodes and arcs, so the bounds stay valid.
"""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.inf


@njit(cache=True, inline="always")
def _push(keys, nodes, size, key, node):
    i = size
    keys[i] = key
    nodes[i] = node
    while i > 0:
        parent = (i - 1) >> 1
        if keys[parent] <= keys[i]:
            break
        keys[parent], keys[i] = keys[i], keys[parent]
        nodes[parent], nodes[i] = nodes[i], nodes[parent]
        i = parent
    return size + 1


@njit(cache=True, inline="always")
def _pop(keys, nodes, size):
    key = keys[0]
    node = nodes[0]
    size -= 1
    keys[0] = keys[size]
    nodes[0] = nodes[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        best = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            best = left + 1
        if keys[i] <= keys[best]:
            break
        keys[i], keys[best] = keys[best], keys[i]
        nodes[i], nodes[best] = nodes[best], nodes[i]
        i = best
    return key, node, size


@njit(cache=True)
def _heuristic(v, target, scale, xy, lm_from, lm_to):
    dx = xy[v, 0] - xy[target, 0]
    dy = xy[v, 1] - xy[target, 1]
    h = scale * np.sqrt(dx * dx + dy * dy)
    for k in range(lm_from.shape[0]):
        a = lm_from[k, target]  # d(L, t) - d(L, v)
        b = lm_from[k, v]
        if a < INF and b < INF and a - b > h:
            h = a - b
        a = lm_to[k, v]  # d(v, L) - d(t, L)
        b = lm_to[k, target]
        if a < INF and b < INF and a - b > h:
            h = a - b
    return h


@njit(cache=True)
def shortest_path(
    indptr,
    head,
    arc_cost,
    edge_cost,
    edge_open,
    arc_open,
    source,
    target,
    scale,
    xy,
    lm_from,
    lm_to,
    g,
    parent,
    seen,
    closed,
    stamp,
    heap_keys,
    heap_nodes,
):
    """One query. Returns (cost, settled, path); cost is inf and path empty when there is no route.

    ``g``, ``parent``, ``seen`` and ``closed`` are workspaces reused across queries: an entry is valid
    only where ``seen``/``closed`` equal ``stamp``, so nothing is cleared between queries.
    """
    use_h = scale > 0.0 or lm_from.shape[0] > 0
    g[source] = edge_cost[source]
    parent[source] = -1
    seen[source] = stamp
    size = 0
    h0 = _heuristic(source, target, scale, xy, lm_from, lm_to) if use_h else 0.0
    size = _push(heap_keys, heap_nodes, size, g[source] + h0, source)
    settled = 0
    found = False
    while size > 0:
        key, u, size = _pop(heap_keys, heap_nodes, size)
        if closed[u] == stamp:
            continue
        closed[u] = stamp
        settled += 1
        if u == target:
            found = True
            break
        gu = g[u]
        for k in range(indptr[u], indptr[u + 1]):
            if arc_open[k] == 0:
                continue
            v = head[k]
            if edge_open[v] == 0 or closed[v] == stamp:
                continue
            nv = gu + arc_cost[k]
            if seen[v] != stamp or nv < g[v]:
                seen[v] = stamp
                g[v] = nv
                parent[v] = u
                hv = _heuristic(v, target, scale, xy, lm_from, lm_to) if use_h else 0.0
                size = _push(heap_keys, heap_nodes, size, nv + hv, v)
    if not found:
        return INF, settled, np.empty(0, dtype=np.int32)
    count = 0
    v = target
    while v != -1:
        count += 1
        v = parent[v]
    path = np.empty(count, dtype=np.int32)
    v = target
    for i in range(count - 1, -1, -1):
        path[i] = v
        v = parent[v]
    return g[target], settled, path


@njit(cache=True)
def one_to_all(indptr, head, weight, arc_open, edge_open, source, dist_out):
    """Dijkstra from ``source`` over all arcs (arc costs only: the source's own cost is 0)."""
    n = indptr.shape[0] - 1
    for i in range(n):
        dist_out[i] = INF
    closed = np.zeros(n, dtype=np.uint8)
    keys = np.empty(head.shape[0] + 1)
    nodes = np.empty(head.shape[0] + 1, dtype=np.int32)
    dist_out[source] = 0.0
    size = _push(keys, nodes, 0, 0.0, source)
    while size > 0:
        d, u, size = _pop(keys, nodes, size)
        if closed[u]:
            continue
        closed[u] = 1
        for k in range(indptr[u], indptr[u + 1]):
            if arc_open[k] == 0:
                continue
            v = head[k]
            if edge_open[v] == 0:
                continue
            nd = d + weight[k]
            if nd < dist_out[v]:
                dist_out[v] = nd
                size = _push(keys, nodes, size, nd, v)


def reverse_csr(indptr: np.ndarray, head: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reversed arc lists: (rev_indptr, rev_head, arc index in the forward arrays)."""
    n = indptr.shape[0] - 1
    tails = np.repeat(np.arange(n, dtype=np.int32), np.diff(indptr))
    order = np.argsort(head, kind="stable").astype(np.int32)
    rev_indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(head, minlength=n), out=rev_indptr[1:])
    return rev_indptr, tails[order].astype(np.int32), order
