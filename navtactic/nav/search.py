"""Exact shortest paths over the compiled road graph: Dijkstra, A* and ALT in one numba kernel.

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


# Layout of the packed arrays of one Router (see :func:`pack`): a query is one numba call with six
# arguments, because numba's per-call cost grows with the number of array arguments (about 60 ns each).
HEADER = 8  # ints[0:8] = n, m, k (landmarks), stamp, unused
STAMP = 3
STAMP_LIMIT = 2**31 - 16


def layout(n: int, m: int, k: int) -> dict[str, tuple[int, int]]:
    """(offset, length) of every region of the packed int32, float64 and uint8 arrays."""
    ints = [
        ("indptr", n + 1),
        ("head", m),
        ("parent", n),
        ("seen", n),
        ("closed", n),
        ("heap_nodes", m + 2),
        ("path", n),
    ]
    floats = [
        ("scale", 1),
        ("arc_cost", m),
        ("edge_cost", n),
        ("xy", 2 * n),
        ("g", n),
        ("heap_keys", m + 2),
        ("lm", 2 * k * n),
    ]
    out: dict[str, tuple[int, int]] = {}
    for prefix, regions, start in (("i:", ints, HEADER), ("f:", floats, 0)):
        off = start
        for name, size in regions:
            out[prefix + name] = (off, size)
            off += size
        out[prefix + "size"] = (off, 0)
    out["o:edge_open"] = (0, n)
    out["o:arc_open"] = (n, m)
    return out


def pack(indptr, head, arc_cost, edge_cost, xy, scale, lm_from, lm_to) -> tuple[np.ndarray, np.ndarray]:
    """The packed (ints, floats) of a graph: CSR, costs, end points, landmark table and work space.

    The landmark table is stored node-major: row v holds d(L_j, v) for every landmark j, then d(v, L_j),
    so a heuristic evaluation reads one contiguous row.
    """
    n, m, k = indptr.shape[0] - 1, head.shape[0], lm_from.shape[0]
    lay = layout(n, m, k)
    ints = np.zeros(lay["i:size"][0], dtype=np.int32)
    floats = np.zeros(lay["f:size"][0], dtype=np.float64)
    ints[:HEADER] = (n, m, k, 0, 0, 0, 0, 0)

    def put(arr, key, values):
        off, size = lay[key]
        arr[off : off + size] = np.ravel(values)

    put(ints, "i:indptr", indptr)
    put(ints, "i:head", head)
    put(floats, "f:scale", [scale])
    put(floats, "f:arc_cost", arc_cost)
    put(floats, "f:edge_cost", edge_cost)
    put(floats, "f:xy", xy)
    if k:
        put(floats, "f:lm", np.hstack((lm_from.T, lm_to.T)))
    return ints, floats


@njit(cache=True)
def query(ints, floats, opens, source, target, mode) -> tuple[float, int, int]:
    """One query on packed arrays. mode 0 = Dijkstra, 1 = A* (straight line), 2 = ALT (landmarks too).

    Returns (cost, settled, count): the route is ints[path offset : + count], source first; count is 0
    and cost inf when there is no route. The work arrays are never cleared: an entry of ``g``/``parent``
    is valid only where ``seen`` (``closed``) equals this query's stamp, kept in ``ints[STAMP]``.
    """
    n = ints[0]
    m = ints[1]
    k = ints[2] if mode == 2 else 0
    kk = 2 * ints[2]
    o = HEADER
    indptr = ints[o : o + n + 1]
    o += n + 1
    head = ints[o : o + m]
    o += m
    parent = ints[o : o + n]
    o += n
    seen = ints[o : o + n]
    o += n
    closed = ints[o : o + n]
    o += n
    heap_nodes = ints[o : o + m + 2]
    o += m + 2
    path = ints[o : o + n]
    scale = floats[0] if mode > 0 else 0.0
    o = 1
    arc_cost = floats[o : o + m]
    o += m
    edge_cost = floats[o : o + n]
    o += n
    xy = floats[o : o + 2 * n]
    o += 2 * n
    g = floats[o : o + n]
    o += n
    heap_keys = floats[o : o + m + 2]
    o += m + 2
    lm = floats[o : o + kk * n]
    edge_open = opens[:n]
    arc_open = opens[n : n + m]

    stamp = ints[STAMP] + 1
    if stamp >= STAMP_LIMIT:
        seen[:] = 0
        closed[:] = 0
        stamp = 1
    ints[STAMP] = stamp
    tx = xy[2 * target]
    ty = xy[2 * target + 1]
    tl = target * kk

    g[source] = edge_cost[source]
    parent[source] = -1
    seen[source] = stamp
    size = _push(heap_keys, heap_nodes, 0, g[source], source)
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
        for a in range(indptr[u], indptr[u + 1]):
            if arc_open[a] == 0:
                continue
            v = head[a]
            if edge_open[v] == 0 or closed[v] == stamp:
                continue
            nv = gu + arc_cost[a]
            if seen[v] != stamp or nv < g[v]:
                seen[v] = stamp
                g[v] = nv
                parent[v] = u
                h = 0.0
                if mode > 0:
                    dx = xy[2 * v] - tx
                    dy = xy[2 * v + 1] - ty
                    h = scale * np.sqrt(dx * dx + dy * dy)
                    vl = v * kk
                    for j in range(k):
                        x = lm[tl + j]  # d(L, t) - d(L, v)
                        y = lm[vl + j]
                        if x < INF and y < INF and x - y > h:
                            h = x - y
                        x = lm[vl + k + j]  # d(v, L) - d(t, L)
                        y = lm[tl + k + j]
                        if x < INF and y < INF and x - y > h:
                            h = x - y
                size = _push(heap_keys, heap_nodes, size, nv + h, v)
    if not found:
        return INF, settled, 0
    count = 0
    v = target
    while v != -1:
        count += 1
        v = parent[v]
    v = target
    for i in range(count - 1, -1, -1):
        path[i] = v
        v = parent[v]
    return g[target], settled, count


@njit(cache=True)
def one_to_all(indptr, head, weight, arc_open, edge_open, source, dist_out) -> None:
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
