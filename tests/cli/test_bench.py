"""The bench commands through the real CLI: each measures both sides and checks their agreement; bad input is
one sentence.

A benchmark's figures are rates of what it ran. To check that they are (and not just that they are positive),
the benchmark module's clock is a :class:`Clock` that only the measured calls move: each call of a measured
step (a Gymnasium env's ``step``, the batched world's or the batched simulator's, a rollout) is counted by the
test and advances the clock by a time of its own, a power of two so that every figure is exact. A rate must
then be the steps counted outside the benchmark over the time they were given, and a ratio the ratio of those
rates. The steps themselves are real."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from tests.conftest import assert_clean_error, run_cli, wait_for_kernels


class Clock:
    """A stand-in for the ``time`` module of a benchmark: ``perf_counter`` reads a clock that only ``tick`` moves."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        return self.now

    def tick(self, seconds: float) -> None:
        self.now += seconds


def timed(clock: Clock, step, seconds: float, calls: Counter, key, size=None, when=None):
    """``step`` that first advances ``clock`` by ``seconds`` and counts the call in ``calls[key]`` (and the
    batch it was given, ``size(args)``, in ``calls[key, "items"]``); only the calls for which ``when(args)``
    holds, if given."""

    def run(*args, **kwargs):
        if when is None or when(args):
            clock.tick(seconds)
            calls[key] += 1
            if size is not None:
                calls[key, "items"] += size(args)
        return step(*args, **kwargs)

    return run


def last_json(proc) -> dict:
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_bench_grid_rates_are_the_steps_it_ran(monkeypatch):
    from navtactic.grid import bench
    from navtactic.grid.env import GridEnv
    from navtactic.grid.world import GridWorld

    clock, calls = Clock(), Counter()
    monkeypatch.setattr(bench, "time", clock)
    # a batched step of 512 grids takes 1/64 s, a Gymnasium step 1/16 s (GridEnv steps the world one grid at a
    # time: those steps are its own)
    batched = timed(clock, GridWorld.step, 1 / 64, calls, "batched", lambda a: len(a[3]), lambda a: len(a[1]) > 1)
    monkeypatch.setattr(GridWorld, "step", batched)
    monkeypatch.setattr(GridEnv, "step", timed(clock, GridEnv.step, 1 / 16, calls, "gym"))
    got = last_json(run_cli("bench", "grid", "--seconds", "0.25", "--batch", "512", "--json"))
    # each side steps until 0.25 s have passed: 16 batched steps of 512 grids, 4 Gymnasium steps
    assert calls == {"batched": 16, ("batched", "items"): 16 * 512, "gym": 4}
    assert got["batched_steps_per_s"] == 16 * 512 / 0.25
    assert got["gym_steps_per_s"] == 4 / 0.25
    assert got["ratio"] == (16 * 512 / 0.25) / (4 / 0.25)
    assert (got["batch"], got["seconds"]) == (512, 0.25)


def test_bench_neat_eval_reports_agreement_with_neat_python(monkeypatch):
    from navtactic.grid import neat_bench

    clock, calls = Clock(), Counter()
    monkeypatch.setattr(neat_bench, "time", clock)
    rollout = neat_bench.grid_rollout

    def batched(net, encoding, grids):
        # a genome's batched rollout takes 1/16 s: twice that in the first of the three timed passes, four times
        # in the last (call 1 loads the kernel; calls 2-4, 5-7 and 8-10 are the passes over the 3 genomes)
        calls["batched"] += 1
        calls["batched", "items"] += len(grids)
        clock.tick({2: 2 / 16, 3: 1 / 16, 4: 4 / 16}.get((calls["batched"] + 4) // 3, 1 / 16))
        return rollout(net, encoding, grids)

    monkeypatch.setattr(neat_bench, "grid_rollout", batched)
    genomes, states = [], []

    def reference(genome, config, encoding, grids):
        clock.tick(1.0)
        genomes.append((genome, config, len(grids)))
        out = original(genome, config, encoding, grids)
        states.append(len(out[2]))
        return out

    original = neat_bench.reference_rollout
    monkeypatch.setattr(neat_bench, "reference_rollout", reference)
    result = last_json(run_cli("bench", "neat-eval", "--genomes", "3", "--grids", "300", "--json"))
    # agreement is the test; the speed-up is a benchmark figure
    assert result["max_abs_diff"] <= 1e-9 and result["returns_equal"] is True
    # the loop played 3 distinct genomes on 300 grids each; the batched side the same grids, 3 times over
    # (its best of three: the middle pass) and once to load its kernel
    assert len({id(g) for g, _, _ in genomes}) == 3 and [n for _, _, n in genomes] == [300] * 3
    assert calls == {"batched": 1 + 3 * 3, ("batched", "items"): (1 + 3 * 3) * 300}
    assert (result["genomes"], result["grids"], result["states"]) == (3, 300, sum(states))
    assert (result["batched_s"], result["loop_s"], result["speedup"]) == (3 / 16, 3.0, 16.0)
    # the evolved genomes' structure, counted here: nodes that are not outputs (inputs have no node genes),
    # connections switched off
    config = genomes[0][1].genome_config
    hidden = [len(set(g.nodes) - set(config.output_keys)) for g, _, _ in genomes]
    disabled = [sum(not c.enabled for c in g.connections.values()) for g, _, _ in genomes]
    assert (result["hidden_nodes_max"], result["disabled_links_max"]) == (max(hidden), max(disabled))
    assert max(hidden) > 0 and max(disabled) > 0  # the evaluator met hidden nodes and disabled links


def tick_envs(monkeypatch, bench, clock: Clock, calls: Counter, seconds: dict[str, float]) -> None:
    """The highway benchmark's environments with timed steps: ``seconds["ours"]`` a step of navtactic's
    (the fast path), ``seconds["stock"]`` one of highway-env's own code, ``seconds["reference"]`` one of the
    stock reference environment (gymnasium.make)."""
    import gymnasium

    make_env, make = bench.make_env, gymnasium.make

    def wrap(env, kind: str):
        env.step = timed(clock, env.step, seconds[kind], calls, kind)
        return env

    def made(name, overrides=None, *args, **kwargs):
        env = make_env(name, overrides, *args, **kwargs)
        return wrap(env, "ours" if (overrides or {}).get("fast_path", True) else "stock")

    monkeypatch.setattr(bench, "make_env", made)
    monkeypatch.setattr(gymnasium, "make", lambda *args, **kwargs: wrap(make(*args, **kwargs), "reference"))


def test_bench_highway_measures_ours_and_stock(monkeypatch):
    from navtactic.highway import bench

    clock, calls = Clock(), Counter()
    monkeypatch.setattr(bench, "time", clock)
    tick_envs(monkeypatch, bench, clock, calls, {"ours": 1 / 64, "stock": 1 / 16, "reference": 1 / 4})
    proc = run_cli(
        "bench",
        "highway",
        "--env",
        "merge",
        "--seconds",
        "0.25",
        "--compare-episodes",
        "1",
        "--compare-steps",
        "30",
        "--json",
    )
    (row,) = last_json(proc)["scenarios"]
    assert row["scenario"] == "merge" and row["reference_id"] == "merge-v0"
    # 0.25 s of each: 16 steps of ours, 4 of highway-env's code, 1 of merge-v0's; then 30 steps on each path
    assert calls == {"ours": 16 + 30, "stock": 4 + 30, "reference": 1}
    assert (row["navtactic_steps_per_s"], row["stock_steps_per_s"], row["reference_steps_per_s"]) == (64, 16, 4)
    fast = row["fast_path"]
    assert fast["steps"] == 30 and fast["first_difference_at_step"] is None and fast["max_position_diff_m"] == 0
    assert (fast["fast_path_steps_per_s"], fast["stock_path_steps_per_s"], fast["fast_path_speedup"]) == (64, 16, 4)
    assert row["fast_steps_per_s"] is None and row["speedup"] is None  # the batched simulator has no merge
    assert_clean_error(run_cli("bench", "highway", "--compare-episodes", "-1"), 2, "--compare-episodes")
    assert_clean_error(run_cli("bench", "highway", "--batch", "0"), 2, "--batch")
    assert_clean_error(run_cli("bench", "highway", "--env", "autobahn"), 2, "unknown highway scenario")


def test_bench_highway_measures_the_batched_simulator(monkeypatch):
    wait_for_kernels()
    from navtactic.highway import bench
    from navtactic.highway.sim.simulator import BatchedHighway

    clock, calls = Clock(), Counter()
    monkeypatch.setattr(bench, "time", clock)
    tick_envs(monkeypatch, bench, clock, calls, {"ours": 1 / 64, "stock": 1 / 16, "reference": 1 / 4})
    step = BatchedHighway.step

    def batched(sim, actions, *args, **kwargs):
        if sim.num_envs == 8:  # the timed simulator (the comparison's has one environment)
            assert len(actions) == 8
            clock.tick(1 / 256)
            calls["batched"] += 1
        return step(sim, actions, *args, **kwargs)

    monkeypatch.setattr(BatchedHighway, "step", batched)
    proc = run_cli(
        "bench",
        "highway",
        "--env",
        "highway-fast",
        "--seconds",
        "0.25",
        "--batch",
        "8",
        "--compare-episodes",
        "1",
        "--compare-steps",
        "25",
        "--json",
    )
    (row,) = last_json(proc)["scenarios"]
    # one untimed step (the kernels load), then 0.25 s of steps of 1/256 s
    assert calls["batched"] == 1 + 64
    assert row["batch"] == 8 and row["fast_steps_per_s"] == 8 * 256
    assert row["stock_steps_per_s"] == 16 and row["speedup"] == 8 * 256 / 16
    assert row["batched"]["steps"] == 25 and row["batched"]["first_event_difference_at_step"] is None
    assert row["max_position_diff_m"] == row["batched"]["max_position_diff_m"] <= 1e-6


def test_bench_routing_times_and_counts_what_it_routed(monkeypatch):
    """navtactic's routers and sumolib in this process on the reference's clock (libsumo runs in a child of
    its own, on the real one); sumolib's answer for one pair is a metre off, which the counts must show."""
    import sumolib

    from navtactic.nav import bench, reference
    from navtactic.nav.router import Router

    clock, calls = Clock(), Counter()
    monkeypatch.setattr(reference, "time", clock)
    # a query's time by router metric and algorithm, four times as long in the first timed pass (the best pass
    # counts); sumolib's 1/16 s, so that its passes stop at the 1 s budget
    seconds = {("time", "alt"): 1 / 1024, ("time", "astar"): 1 / 512, ("time", "dijkstra"): 1 / 256}
    seconds[("length", "alt")] = 1 / 2048
    warm = {("time", "alt"): 5, ("time", "astar"): 5, ("time", "dijkstra"): 0, ("length", "alt"): 5}
    route = Router.route

    def timed_route(self, source, target, algo="astar", *args, **kwargs):
        key = (self.metric, algo)
        calls[key] += 1
        clock.tick(seconds[key] * (4 if warm[key] < calls[key] <= warm[key] + 20 else 1))
        return route(self, source, target, algo, *args, **kwargs)

    monkeypatch.setattr(Router, "route", timed_route)
    monkeypatch.setattr(
        sumolib.net.Net, "getShortestPath", timed(clock, sumolib.net.Net.getShortestPath, 1 / 16, calls, "sumolib")
    )
    asked: dict[str, list] = {}
    libsumo_routes, sumolib_routes = bench.libsumo_routes, bench.sumolib_routes

    def libsumo_side(path, pairs, algorithm):
        asked[algorithm] = list(pairs)
        return libsumo_routes(path, pairs, algorithm)

    def sumolib_side(net, pairs):
        asked["sumolib"] = list(pairs)
        out = sumolib_routes(net, pairs)
        out["costs"][2] += 1.0
        return out

    monkeypatch.setattr(bench, "libsumo_routes", libsumo_side)
    monkeypatch.setattr(bench, "sumolib_routes", sumolib_side)
    proc = run_cli(
        "bench", "routing", "detour", "--queries", "20", "--sumolib-queries", "8", "--landmarks", "2", "--json"
    )
    r = last_json(proc)
    assert (r["queries"], r["sumolib_queries"], r["landmarks"]) == (20, 8, 2)
    assert (
        len(asked["dijkstra"]) == 20 and asked["astar"] == asked["dijkstra"] and asked["sumolib"] == asked["astar"][:8]
    )
    # 5 warm-up queries of three kinds, then 5 timed passes of each kind over the 20 pairs (all five inside the
    # 1 s budget); sumolib's passes of 8 queries take 0.5 s: two, then the budget is spent
    assert calls == {
        ("time", "alt"): 5 + 5 * 20,
        ("time", "astar"): 5 + 5 * 20,
        ("length", "alt"): 5 + 5 * 20,
        ("time", "dijkstra"): 5 * 20,
        "sumolib": 2 * 8,
    }
    assert (r["navtactic_passes"], r["sumolib_passes"]) == (5, 2)
    ms = {key: 1e3 * value for key, value in seconds.items()}  # per query
    assert r["navtactic_ms"] == pytest.approx(ms["time", "alt"], rel=1e-12)
    assert r["navtactic_astar_ms"] == pytest.approx(ms["time", "astar"], rel=1e-12)
    assert r["navtactic_dijkstra_ms"] == pytest.approx(ms["time", "dijkstra"], rel=1e-12)
    assert r["navtactic_length_ms"] == pytest.approx(ms["length", "alt"], rel=1e-12)
    assert r["sumolib_ms"] == pytest.approx(1e3 / 16, rel=1e-12)
    assert r["ratio_sumolib"] == pytest.approx(ms["length", "alt"] / (1e3 / 16), rel=1e-12)
    for reference_ms in ("libsumo_dijkstra_ms", "libsumo_astar_ms"):  # libsumo's own times, from its child
        name = reference_ms.removesuffix("_ms")
        assert r[f"ratio_{name}"] == pytest.approx(ms["time", "alt"] / r[reference_ms], rel=1e-12)
        assert r[f"ratio_astar_{name}"] == pytest.approx(ms["time", "astar"] / r[reference_ms], rel=1e-12)
    # the metre sumolib is off on one pair is one length mismatch; the rest agree
    assert (r["length_mismatches"], r["time_mismatches"], r["internal_mismatches"], r["cost_mismatches"]) == (
        1,
        0,
        0,
        1,
    )
    assert r["libsumo_astar_better"] == 0
