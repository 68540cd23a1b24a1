"""The random streams: numpy's ``Generator`` draws (the 53-bit uniform double, Lemire's bounded integers)
done in the kernels on a PCG64's raw 64-bit words, so that a road is drawn from the same numbers as
highway-env draws it."""

from __future__ import annotations

import numpy as np

from navtactic.highway.sim.layout import RNG_SHORT, jit

MASK32 = np.uint64(0xFFFFFFFF)


@jit
def _next64(words, pos, b, errors):
    if pos[b] >= words.shape[1]:
        errors[b] |= RNG_SHORT
        return np.uint64(0)
    w = words[b, pos[b]]
    pos[b] += 1
    return w


@jit
def uniform(words, pos, b, errors, low, high) -> float:
    """Generator.uniform(low, high): low + (high - low) * next_double (PCG64's 53-bit double)."""
    return low + (high - low) * ((_next64(words, pos, b, errors) >> np.uint64(11)) * (1.0 / 9007199254740992.0))


@jit
def _next_uint32(words, pos, has32, u32, b, errors):
    if has32[b]:
        has32[b] = 0
        return u32[b]
    w = _next64(words, pos, b, errors)
    has32[b] = 1
    u32[b] = w >> np.uint64(32)
    return w & MASK32


@jit
def integers(words, pos, has32, u32, b, errors, n) -> int | np.int64:
    """Generator.integers(0, n) (and Generator.choice(n)) for 1 <= n < 2**32: Lemire's bounded 32-bit draw."""
    rng = np.uint64(n - 1)
    if rng == 0:
        return 0
    excl = rng + np.uint64(1)
    m = _next_uint32(words, pos, has32, u32, b, errors) * excl
    leftover = m & MASK32
    if leftover < excl:
        threshold = (MASK32 - rng) % excl
        while leftover < threshold:
            m = _next_uint32(words, pos, has32, u32, b, errors) * excl
            leftover = m & MASK32
    return np.int64(m >> np.uint64(32))
