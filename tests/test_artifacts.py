"""Atomic writes: the file appears whole, with the permissions an ordinary write would give it."""

from __future__ import annotations

import os
import stat

from navtactic.artifacts import atomic_write_text


def test_an_atomic_write_gets_the_modes_of_an_ordinary_write(tmp_path):
    atomic_write_text(tmp_path / "atomic.md", "figures\n")
    (tmp_path / "plain.md").write_text("figures\n", encoding="utf-8")
    modes = [stat.S_IMODE(os.stat(tmp_path / name).st_mode) for name in ("atomic.md", "plain.md")]
    assert modes[0] == modes[1]  # not mkstemp's 0600
    assert (tmp_path / "atomic.md").read_text(encoding="utf-8") == "figures\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
