"""The compiled-graph cache: a second load skips sumolib, an edited file is compiled afresh, a damaged or
pickled cache entry is ignored (never unpickled), and a cached graph equals a freshly compiled one."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import navtactic.nav.graph as graph_mod
from navtactic.nav.graph import _ARRAYS, load_graph
from navtactic.nav.router import Router


@pytest.fixture()
def cached(tmp_path, monkeypatch, nets):
    """A copy of the detour network, with the graph cache in a temporary folder; counts compilations."""
    net = tmp_path / "detour.net.xml"
    shutil.copy(nets["detour"], net)
    monkeypatch.setattr(graph_mod, "graph_cache_path", lambda src, d, v: tmp_path / f"{d[:20]}-{v}.npz")
    calls = []
    real = graph_mod.compile_graph
    monkeypatch.setattr(graph_mod, "compile_graph", lambda *a, **k: calls.append(1) or real(*a, **k))
    return net, tmp_path, calls


def same_graph(a, b) -> None:
    for name in _ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert a.edge_ids == b.edge_ids and a.junction_ids == b.junction_ids and a.internal_ids == b.internal_ids
    assert a.max_speed == b.max_speed and a.has_geo == b.has_geo and a.index == b.index
    assert all(np.array_equal(p, q) for p, q in zip(a.shapes, b.shapes, strict=True))


def test_second_load_comes_from_cache_and_equals_compiled(cached):
    net, folder, calls = cached
    first = load_graph(net, cache=True)
    assert calls == [1] and len(list(folder.glob("*.npz"))) == 1
    second = load_graph(net, cache=True)
    assert calls == [1]  # no second compilation
    same_graph(first, second)
    assert Router(second, "length").route("a", "out").cost == Router(first, "length").route("a", "out").cost
    load_graph(net, vclass="bus", cache=True)  # another class is another entry
    assert calls == [1, 1] and len(list(folder.glob("*.npz"))) == 2


def test_edited_network_is_compiled_afresh(cached):
    net, folder, calls = cached
    before = load_graph(net, cache=True)
    text = net.read_text(encoding="utf-8")
    assert 'speed="10.00"' in text
    net.write_text(text.replace('speed="10.00"', 'speed="5.00"'), encoding="utf-8")
    after = load_graph(net, cache=True)
    assert calls == [1, 1]
    assert after.speed.min() < before.speed.min()


@pytest.mark.parametrize("damage", ["garbage", "pickled", "other digest"])
def test_damaged_or_pickled_entry_is_ignored(cached, damage):
    net, folder, calls = cached
    good = load_graph(net, cache=True)
    (entry,) = folder.glob("*.npz")
    if damage == "garbage":
        entry.write_bytes(b"PK\x03\x04 not a zip at all")
    elif damage == "pickled":  # an object array would need pickle to load: np.load refuses it
        with open(entry, "wb") as fh:
            np.savez(fh, meta=np.array([{"version": 1}], dtype=object))
    else:
        z = dict(np.load(entry, allow_pickle=False))
        z["meta"] = np.array('{"version": 1, "digest": "0", "vclass": "passenger"}')
        with open(entry, "wb") as fh:
            np.savez(fh, **z)
    again = load_graph(net, cache=True)
    assert calls == [1, 1]  # compiled again instead of trusting the entry
    same_graph(good, again)
    assert np.load(entry, allow_pickle=False)["meta"].dtype.kind == "U"  # rewritten as a good entry


def test_other_files_are_not_cached_by_default(cached):
    net, folder, calls = cached
    load_graph(net)
    load_graph(net)
    assert calls == [1, 1] and not list(folder.glob("*.npz"))
