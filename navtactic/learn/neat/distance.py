"""neat-python's genomic distance of two genomes as one compiled function, bit for bit.

``DefaultGenome.distance`` matches the two genomes' node and link genes by key and sums the
attribute differences of the matching ones. Done with numpy per pair (two key intersections, a few
small arrays), one distance costs tens of microseconds, and speciation asks for some 4,500 of them a
generation with a population of 150: more than a third of a ``neat-thesis`` generation
(results/neat-distance.md). Here the matching
walks the two sorted key arrays once, and the sums are numpy's own pairwise summation (``sum`` of a
contiguous float64 array: eight accumulators in blocks of up to 128, halves above that, from 0.0), so
every distance is the float the numpy version gave, and a run is the same run.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_BLOCK = 128
"""numpy's PW_BLOCKSIZE."""


@njit(cache=True)
def block_sum(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise sum of ``a[lo:lo + n]`` for ``n <= 128``: eight accumulators, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    end = n - n % 8
    while i < end:
        j = lo + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` as numpy computes it for a contiguous float64 array (without the 0.0 start):
    above 128 values, the sum of the two halves (the first a multiple of 8 long), each summed so.
    numpy recurses; here an explicit stack does (a cached compiled recursion is not safe in numba)."""
    if n <= _BLOCK:
        return block_sum(a, lo, n)
    los = np.empty(64, np.int64)
    ns = np.empty(64, np.int64)
    state = np.zeros(64, np.int64)  # 0 new, 1 left half pending, 2 right half pending
    left = np.empty(64)
    sp = 0
    los[0], ns[0] = lo, n
    ret = 0.0
    while sp >= 0:
        m = ns[sp]
        if m <= _BLOCK:
            ret = block_sum(a, los[sp], m)
            sp -= 1
            continue
        half = m // 2
        half -= half % 8
        if state[sp] == 0:
            state[sp] = 1
            los[sp + 1], ns[sp + 1], state[sp + 1] = los[sp], half, 0
            sp += 1
        elif state[sp] == 1:
            left[sp] = ret
            state[sp] = 2
            los[sp + 1], ns[sp + 1], state[sp + 1] = los[sp] + half, m - half, 0
            sp += 1
        else:
            ret = left[sp] + ret
            sp -= 1
    return ret


@njit(cache=True)
def numpy_sum(a: np.ndarray, n: int) -> float:
    """``a[:n].sum()`` of a contiguous float64 array, the float numpy returns."""
    return 0.0 + pairwise_sum(a, 0, n)


@njit(cache=True)
def matches(k1: np.ndarray, k2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the keys two sorted unique key arrays share, in key order (``np.intersect1d``'s
    ``return_indices``), found by walking both arrays once."""
    i1 = np.empty(min(len(k1), len(k2)), np.int64)
    i2 = np.empty_like(i1)
    i = j = m = 0
    while i < len(k1) and j < len(k2):
        if k1[i] == k2[j]:
            i1[m], i2[m] = i, j
            m += 1
            i += 1
            j += 1
        elif k1[i] < k2[j]:
            i += 1
        else:
            j += 1
    return i1[:m], i2[:m]


@njit(cache=True)
def genome_distance(nk1, nv1, nc1, ck1, cv1, nk2, nv2, nc2, ck2, cv2, coeff, disjoint_coeff) -> float:
    """The distance of two genomes from their sorted gene arrays (:meth:`ObjectGenome.arrays`).

    ``nk`` node keys, ``nv`` their (bias, response, time constant), ``nc`` their (activation,
    aggregation) codes, ``ck`` link keys, ``cv`` their (weight, enabled). Every operation is the numpy
    version's, in its order.
    """
    distance = 0.0
    n1, n2 = len(nk1), len(nk2)
    c1, c2 = len(ck1), len(ck2)
    buf = np.empty(max(3 * min(n1, n2), min(c1, c2)))
    if n1 or n2:
        i1, i2 = matches(nk1, nk2)
        act = agg = 0
        for m in range(len(i1)):
            i, j = i1[m], i2[m]
            for t in range(3):  # numpy sums the (common, 3) differences row by row
                buf[3 * m + t] = abs(nv1[i, t] - nv2[j, t])
            act += nc1[i, 0] != nc2[j, 0]
            agg += nc1[i, 1] != nc2[j, 1]
        d = numpy_sum(buf, 3 * len(i1))
        d += act  # as numpy's version: the activation mismatches added, then the aggregation ones
        d += agg
        distance += (d * coeff + disjoint_coeff * (n1 + n2 - 2 * len(i1))) / max(n1, n2)
    if c1 or c2:
        i1, i2 = matches(ck1, ck2)
        flips = 0
        for m in range(len(i1)):
            buf[m] = abs(cv1[i1[m], 0] - cv2[i2[m], 0])
            flips += cv1[i1[m], 1] != cv2[i2[m], 1]
        diff = numpy_sum(buf, len(i1)) + flips
        distance += (diff * coeff + disjoint_coeff * (c1 + c2 - 2 * len(i1))) / max(c1, c2)
    return distance


def numpy_distance(genome0, genome1, config) -> float:
    """The same distance in numpy, as the genome computed it before :func:`genome_distance`: the reference
    the tests and ``benchmarks/neat_genome.py --compare distance`` hold the compiled one to."""
    nk1, nv1, ns1, _, ck1, cv1 = genome0.arrays()
    nk2, nv2, ns2, _, ck2, cv2 = genome1.arrays()
    coeff, disjoint_coeff = config.compatibility_weight_coefficient, config.compatibility_disjoint_coefficient
    distance = 0.0
    if len(nk1) or len(nk2):
        _, i1, i2 = np.intersect1d(nk1, nk2, assume_unique=True, return_indices=True)
        d = np.abs(nv1[i1] - nv2[i2]).sum()
        d += sum(ns1[a][0] != ns2[b][0] for a, b in zip(i1.tolist(), i2.tolist(), strict=True))
        d += sum(ns1[a][1] != ns2[b][1] for a, b in zip(i1.tolist(), i2.tolist(), strict=True))
        disjoint = len(nk1) + len(nk2) - 2 * len(i1)
        distance += (d * coeff + disjoint_coeff * disjoint) / max(len(nk1), len(nk2))
    if len(ck1) or len(ck2):
        _, i1, i2 = np.intersect1d(ck1, ck2, assume_unique=True, return_indices=True)
        diff = np.abs(cv1[i1, 0] - cv2[i2, 0]).sum() + (cv1[i1, 1] != cv2[i2, 1]).sum()
        disjoint = len(ck1) + len(ck2) - 2 * len(i1)
        distance += (diff * coeff + disjoint_coeff * disjoint) / max(len(ck1), len(ck2))
    return float(distance)
