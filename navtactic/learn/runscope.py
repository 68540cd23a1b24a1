"""Process-wide state scoped to one run, so that runs in one process cannot influence each other.

Two libraries keep state per process: Python's ``random`` module (neat-python draws every random
number from it) and torch (its default generator, its thread count, denormal flushing). A run keeps
its own :class:`RunRandom` and enters it only while it works; torch settings are set for the run by
:func:`torch_run` / :func:`torch_settings` and restored when it ends. Scopes are per thread of work,
not thread-safe: two runs may alternate in one thread, not run in two threads at once.
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from contextlib import contextmanager

import torch


class RunRandom:
    """A run's own state of Python's ``random`` module, swapped in only inside :meth:`active`."""

    def __init__(self, seed: int | None = None, state: tuple | None = None) -> None:
        self.state = state if state is not None else random.Random(seed).getstate()

    @contextmanager
    def active(self) -> Iterator[None]:
        """Module-level ``random`` draws from this run's state; the caller's state is put back after."""
        outer = random.getstate()
        random.setstate(self.state)
        try:
            yield
        finally:
            self.state = random.getstate()
            random.setstate(outer)


def flushing_denormals() -> bool:
    """Whether torch flushes subnormal floats to zero in this process (torch has no getter)."""
    return bool((torch.tensor([1e-39], dtype=torch.float32) * 1.0).item() == 0.0)


@contextmanager
def torch_settings(threads: int, flush_denormal: bool = True) -> Iterator[None]:
    """torch runs on ``threads`` threads (and flushes subnormal floats) inside; both are restored after.

    Subnormal floats: Adam's moments of weights that rarely see a gradient decay into them, and the
    CPU handles them tens of times slower, so learners flush them to zero.
    """
    threads_before, flush_before = torch.get_num_threads(), flushing_denormals()
    torch.set_num_threads(threads)
    torch.set_flush_denormal(flush_denormal)
    try:
        yield
    finally:
        torch.set_num_threads(threads_before)
        torch.set_flush_denormal(flush_before)


@contextmanager
def torch_run(seed: int, threads: int, flush_denormal: bool = True) -> Iterator[None]:
    """:func:`torch_settings`, and torch's default generator seeded with ``seed``; the caller's
    generator state is restored after."""
    with torch.random.fork_rng(devices=[]), torch_settings(threads, flush_denormal):
        torch.manual_seed(seed)
        yield
