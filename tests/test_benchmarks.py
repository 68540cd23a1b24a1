"""The benchmarks' own arithmetic: safety at scale's exact Poisson intervals and its pooling of the seeds."""

from __future__ import annotations

import importlib.util

import pytest

from tests.conftest import ROOT


def load_benchmark(name: str):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_safety_at_scale_rates_carry_exact_poisson_intervals_and_pool_the_seeds():
    safety = load_benchmark("safety_at_scale")
    assert safety.poisson_interval(0, 1.0) == pytest.approx((0.0, 3.6889), abs=1e-4)  # Garwood's table
    assert safety.poisson_interval(10, 2.0) == pytest.approx((4.7954 / 2, 18.3904 / 2), abs=1e-4)
    row = {"experiment": "e", "policy": "p", "episodes": 10, "offroad": 0, "mean_speed": 20.0}
    d = {
        "command": "python benchmarks/safety_at_scale.py",
        "episodes": 10,
        "seed": 0,
        "environment": {"cpus": 2, "python": "3.11", "loadavg_1min_end": 1.0},
        "rows": [{**row, "seed": 0, "collisions": 1, "km": 4.0}, {**row, "seed": 1, "collisions": 3, "km": 6.0}],
    }
    text = safety.report(d)
    assert "| e/p | 0 | 10 | 4 | 1 | 250.00 [" in text
    assert "| **e/p, 2 seeds pooled** | — | 20 | 10 | 4 | 400.00 [" in text


def test_safety_at_scale_shares_a_policys_episodes_among_its_seeds_on_request():
    safety = load_benchmark("safety_at_scale")
    entries = [{"experiment": "e", "policy": "p", "seed": s} for s in (0, 1, 2)]
    entries.append({"experiment": "e", "policy": "idm", "seed": None})
    assert safety.episode_counts(entries, 100, split=False) == [100, 100, 100, 100]
    assert safety.episode_counts(entries, 100, split=True) == [34, 34, 34, 100]


def test_sumo_transfer_pairs_each_policy_s_corridor_and_sumo_rows_and_measures_the_gap(tmp_path):
    import csv

    transfer = load_benchmark("sumo_transfer")
    fields = ["experiment", "level", "policy", "train_seed", "route_completed", "collision", "mean_speed", "end"]
    rows = []
    for seed in ("0", "1"):
        for i in range(10):  # the corridor: every route completed at 25 m/s; SUMO: 7 of 10, one collision, 20 m/s
            rows.append(["a10", "corridor", "ppo-residual", seed, "True", "False", "25.0", ""])
            end = "route completed" if i < 7 else "collision" if i == 9 else "time limit"
            rows.append(["a10-sumo", "sumo", "ppo-residual", seed, str(i < 7), str(i == 9), "20.0", end])
    rows.append(["residual", "highway", "dqn-residual", "0", "", "False", "22.0", ""])  # not a route: left out
    with (tmp_path / "episodes.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(fields)
        w.writerows(rows)
    data = transfer.measure(tmp_path)
    (e,) = data["routes"]["a10"].values()
    assert list(data["routes"]) == ["a10"] and e["seeds"] == ["0", "1"]
    assert e["corridor"]["completion"]["mean"] == 1.0 and e["sumo"]["completion"]["mean"] == pytest.approx(0.7)
    assert e["gap"]["completion"]["mean"] == pytest.approx(-0.3) and e["gap"]["speed"]["mean"] == pytest.approx(-5.0)
    low, high = e["gap"]["completion"]["ci"]
    assert low < -0.3 < high < 0  # completion surely fell
    assert e["gap"]["speed"]["ci"] == pytest.approx((-5.0, -5.0))
    md = transfer.report(data)
    assert "| ppo-residual | | **gap** | | -30.0% [" in md and "70.0% completed, 10.0% collisions: not met" in md
    assert "How the SUMO drives ended: ppo-residual 14 route completed, 4 time limit, 2 collision." in md


def test_stock_agreement_pairs_each_stock_episode_with_its_batched_twin(tmp_path):
    import csv

    agreement = load_benchmark("stock_agreement")
    fields = ["experiment", "policy", "train_seed", "episode", "collision", "offroad", "time_limit"]
    fields += ["route_completed", "mean_speed"]
    rows = []
    for i in range(4):  # batched: 4 episodes; stock: the first 3, the third ends in a collision there only
        rows.append(["fast", "ppo", "0", i, "False", "False", "True", "", "22.0"])
    for i in range(3):
        crash = str(i == 2)
        rows.append(["stock", "ppo", "0", i, crash, "False", str(i != 2), "", "22.0" if i == 0 else "22.005"])
    rows.append(["stock", "idm", "", 0, "False", "False", "True", "", "21.0"])  # no batched twin: left out
    with (tmp_path / "episodes.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(fields)
        w.writerows(rows)
    data = agreement.measure(tmp_path, [("fast", "stock")])
    (p,) = data["policies"]
    assert (p["policy"], p["episodes"], p["agree"]) == ("ppo", 3, 2)  # 22.005 is within 0.01 m/s; the crash is not
    assert p["collision_batched"] == 0.0 and p["collision_stock"] == pytest.approx(1 / 3)
    assert "2 of 3 episodes agree (66.7%)" in agreement.report(data)


def test_safety_at_scale_adds_new_policies_to_the_rows_it_measured_before():
    safety = load_benchmark("safety_at_scale")
    row = {"episodes": 10, "offroad": 0, "mean_speed": 20.0, "collisions": 1, "km": 4.0}
    before = {
        "command": "python benchmarks/safety_at_scale.py --policy idm",
        "rows": [
            {**row, "experiment": "e", "policy": "idm", "seed": None},
            {**row, "experiment": "e", "policy": "p", "seed": 0},
        ],
    }
    again = {**row, "experiment": "e", "policy": "p", "seed": 0, "collisions": 5, "command": "new", "split_seeds": True}
    other = {**row, "experiment": "e", "policy": "q", "seed": 1, "command": "new", "split_seeds": True}
    rows = safety.merge_rows(before, [again, other])
    assert [(r["policy"], r["collisions"], r["command"]) for r in rows] == [
        ("idm", 1, "python benchmarks/safety_at_scale.py --policy idm"),  # kept, named by the command that made it
        ("p", 5, "new"),  # measured again: the new row replaces the old
        ("q", 1, "new"),
    ]
    d = {"commands": ["python benchmarks/safety_at_scale.py --policy idm", "new"], "seed": 0, "rows": rows}
    d["environment"] = {"cpus": 2, "python": "3.11", "loadavg_1min_end": 1.0}
    md = safety.report(d)
    assert "--policy idm` and then `new`" in md and "| e/q | 1 | 10 |" in md
