"""The benchmarks' own arithmetic: safety at scale's incidents, their pooling over the seeds and their ranking;
the SUMO transfer's pairing and the stock agreement's."""

from __future__ import annotations

import importlib.util

import pytest

from navtactic.stats import binomial_ci95, poisson_ci95, share_difference_ci95
from tests.conftest import ROOT


def load_benchmark(name: str):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_safety_at_scale_counts_incidents_of_every_kind_pools_the_seeds_and_ranks_by_incidents():
    safety = load_benchmark("safety_at_scale")
    row = {"experiment": "e", "policy": "p", "episodes": 10, "mean_speed": 20.0, "missed_lanes": 0}
    d = {
        "command": "python benchmarks/safety_at_scale.py",
        "seed": 0,
        "environment": {"cpus": 2, "python": "3.11", "loadavg_1min_end": 1.0},
        "rows": [
            {**row, "seed": 0, "collisions": 1, "offroad": 2, "km": 4.0},
            {**row, "seed": 1, "collisions": 3, "offroad": 0, "km": 6.0, "mean_speed": 30.0},
            {**row, "policy": "idm", "seed": None, "collisions": 1, "offroad": 0, "km": 10.0},
        ],
    }
    text = safety.report(d)
    low, high = poisson_ci95(3, 0.004)  # seed 0: 1 collision and 2 off-road ends in 4 km
    assert f"| e/p | 0 | 10 | 4 | 3 | 750.00 [{low:.2f}, {high:.2f}] | 1 | 250.00 [" in text
    assert "| 2 | 500.00 [" in text  # its off-road ends, each kind beside the incidents
    # the seeds pooled: 6 incidents in 10 km, the mean speed over all 20 episodes
    assert "| **e/p, 2 seeds pooled** | — | 20 | 10 | 6 | 600.00 [" in text and "| 25.00 |" in text
    ranked = text[text.index("## Ranked") : text.index("## Every row")]
    assert ranked.index("| 1 | e/idm | — | 10 | 100.00 [") < ranked.index("| 2 | e/p | 2 | 10 | 600.00 [")
    assert "| 6.00 | 25.00 |" in ranked  # 6 times IDM+MOBIL's incidents per kilometre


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
    assert (low, high) == pytest.approx(share_difference_ci95((20, 20), (14, 20)))  # Newcombe's, for two shares
    assert low < -0.3 < high < 0  # completion surely fell
    assert e["sumo"]["collisions"]["ci"] == pytest.approx(binomial_ci95(2, 20))  # exact: 2 collisions in 20 drives
    assert e["gap"]["speed"]["ci"] == pytest.approx((-5.0, -5.0))
    md = transfer.report(data)
    assert f"| ppo-residual | | **gap** | | -30.0% [{100 * low:.1f}, {100 * high:.1f}]" in md
    up = 100 * binomial_ci95(2, 20)[1]
    assert (
        f"70.0% completed (lower end {100 * binomial_ci95(14, 20)[0]:.1f}%), 10.0% collisions (upper end {up:.1f}%)"
        in md
    )
    # the goal is judged on the intervals: no collision in 20 drives is still up to 16.8%, more than 2%
    (e["sumo"]["collisions"]["mean"], e["sumo"]["completion"]["mean"]) = (0.0, 1.0)
    assert "100.0% completed (lower end 83.2%), 0.0% collisions (upper end 16.8%): not met" in transfer.report(data)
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
    data["batch"], data["pairs"], data["stem"] = "runs/x", [("fast", "stock")], "x/agreement"  # the command as run
    assert "`python benchmarks/stock_agreement.py --batch runs/x --pair fast:stock --stem x/agreement`" in (
        agreement.report(data)
    )


def test_safety_at_scale_adds_new_policies_to_the_rows_it_measured_before():
    safety = load_benchmark("safety_at_scale")
    row = {"episodes": 10, "offroad": 0, "missed_lanes": 0, "mean_speed": 20.0, "collisions": 1, "km": 4.0}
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


def test_the_frontier_is_read_between_its_points_and_a_seed_is_beyond_it_only_with_the_intervals_apart():
    frontier = load_benchmark("frontier")

    def seed_at(speed: float) -> dict:
        return {"episodes": 1000, "offroad": 0, "missed_lanes": 0, "km": 1000.0, "mean_speed": speed}

    point = {"episodes": 1000, "offroad": 0, "missed_lanes": 0}
    points = [
        {**point, "correction": 0.0, "collisions": 10, "km": 1000.0, "mean_speed": 20.0},
        {**point, "correction": 0.5, "collisions": 1000, "km": 1000.0, "mean_speed": 22.0},
    ]
    rate, low, high = frontier.frontier_at(points, 21.0)
    assert rate == pytest.approx(100.0)  # halfway in speed: the geometric mean of 10 and 1,000 per 1,000 km
    lows = [poisson_ci95(n, 1.0)[0] for n in (10, 1000)]
    assert low == pytest.approx((lows[0] * lows[1]) ** 0.5)
    assert frontier.frontier_at(points, 22.5) is None  # faster than every point: no rule to compare with
    slower = frontier.frontier_at(points, 19.0)  # a rule as fast or faster, the slowest point, holds 10 per 1,000 km
    assert slower == pytest.approx((10.0, *poisson_ci95(10, 1.0)))
    assert frontier.verdict(points, {**seed_at(19.0), "collisions": 40}) == "behind"
    seed = {"episodes": 1000, "offroad": 0, "missed_lanes": 0, "km": 1000.0, "mean_speed": 21.0}
    assert frontier.verdict(points, {**seed, "collisions": 20}) == "beyond"  # 20 per 1,000 km, the frontier 100
    assert frontier.verdict(points, {**seed, "collisions": 95}) == "on it (the intervals overlap)"
    assert frontier.verdict(points, {**seed, "collisions": 400}) == "behind"
    assert (
        frontier.verdict(points, {**seed, "collisions": 1, "mean_speed": 25.0}) == "faster than the frontier's points"
    )


def test_the_frontier_is_the_points_no_other_beats_and_a_tuning_is_checked():
    import argparse

    frontier = load_benchmark("frontier")
    point = {"episodes": 1000, "offroad": 0, "missed_lanes": 0, "km": 1000.0}
    slow_safe = {**point, "correction": 0.0, "collisions": 10, "mean_speed": 20.0}
    fast = {**point, "correction": 0.5, "collisions": 1000, "mean_speed": 22.0}
    beaten = {**point, "correction": 0.0, "ego_idm": {"politeness": 0.3}, "collisions": 50, "mean_speed": 19.5}
    better = {**point, "correction": 0.0, "ego_idm": {"time_wanted": 1.0}, "collisions": 30, "mean_speed": 21.0}
    assert frontier.efficient([fast, beaten, slow_safe, better]) == [slow_safe, better, fast]
    # the frontier at 20.5 m/s is now read between 10 at 20 m/s and 30 at 21 m/s, not towards 1,000 at 22
    assert frontier.frontier_at([slow_safe, beaten, fast, better], 20.5)[0] == pytest.approx((10 * 30) ** 0.5)
    assert frontier.label(better) == "time_wanted 1" and frontier.label(fast) == "d = 0.5"
    assert frontier.key(slow_safe) != frontier.key(beaten)
    assert frontier.parse_tune("time_wanted=1.0, politeness=0.3") == {"time_wanted": 1.0, "politeness": 0.3}
    for bad, words in (("time_wanted", "NAME=NUMBER"), ("gap=1", "no parameter 'gap'"), ("politeness=2", "up to 1")):
        with pytest.raises(argparse.ArgumentTypeError, match=words):
            frontier.parse_tune(bad)


def test_an_episode_ends_in_one_incident_at_most():
    from navtactic.highway.episode import Episode
    from navtactic.highway.evaluation import incident_counts, incidents, pool_counts

    def episode(collision=False, offroad=False, missed=None, speed=20.0, kind=None):
        return Episode(
            0, 10, 2.0, 0.0, 100.0, speed, collision, offroad, False, missed_lane=missed, collision_kind=kind
        )

    rows = [
        episode(True, True, kind="rear-end"),
        episode(offroad=True),
        episode(missed=True),
        episode(True, missed=True, kind="rear-ended"),
        episode(),
    ]
    counts = incident_counts(rows)
    assert (counts["collisions"], counts["offroad"], counts["missed_lanes"], incidents(counts)) == (2, 1, 1, 4)
    assert counts["collision_kinds"] == {"rear-end": 1, "rear-ended": 1}
    assert counts["km"] == pytest.approx(0.5) and counts["episodes"] == 5
    other = incident_counts([episode(speed=30.0), episode(True, kind="rear-end")])
    both = pool_counts([counts, other])
    assert incidents(both) == 5 and both["episodes"] == 7 and both["mean_speed"] == pytest.approx((6 * 20 + 30) / 7)
    assert both["collision_kinds"] == {"rear-end": 2, "rear-ended": 1}
    safety = load_benchmark("safety_at_scale")
    d = {"commands": ["c"], "seed": 0, "environment": {"cpus": 2, "python": "3.11", "loadavg_1min_end": 1.0}}
    row = {"experiment": "e", "policy": "idm", "seed": None, **both}
    text = safety.report({**d, "rows": [row]})
    assert "| e/idm | 1 | 3 | 2 (2857.14) | 1 (1428.57) | 0 (0.00) | 0 (0.00) | 0 (0.00) |" in text  # in 0.7 km
    old = {k: v for k, v in row.items() if k != "collision_kinds"}  # a row measured before kinds were counted
    assert "## Who hit whom" not in safety.report({**d, "rows": [old]})
