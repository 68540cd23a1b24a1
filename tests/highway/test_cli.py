"""``navtactic tactical eval`` through the real CLI: the JSON contract and bad input."""

from __future__ import annotations

import json

import pytest

from tests.conftest import assert_clean_error, run_cli


def test_eval_baseline_json_contract():
    proc = run_cli("tactical", "eval", "--baseline", "idm", "--env", "highway-fast", "--episodes", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert (got["policy"], got["env"], got["episodes"]) == ("idm", "highway-fast", 2)
    for key in ("collision_rate", "offroad_rate", "mean_speed", "mean_return", "mean_progress_m"):
        low, high = got[f"{key}_ci"]
        assert low <= got[key] <= high, key
    assert got["collision_rate"] == 0 and 15 < got["mean_speed"] < 30  # IDM's target is the 30 m/s limit
    assert "mean forward speed" in proc.stdout and "m/s [" in proc.stdout


@pytest.mark.parametrize(
    "args,words",
    [
        (["--baseline", "rally", "--env", "highway-fast"], ["unknown driver", "rally"]),
        (["--baseline", "idm", "--env", "autobahn"], ["unknown highway scenario", "autobahn"]),
        (["--baseline", "idm", "--env", "merge", "--episodes", "0"], ["--episodes", "positive"]),
    ],
)
def test_eval_bad_input_is_one_sentence(args, words):
    assert_clean_error(run_cli("tactical", "eval", *args), 2, *words)


def test_bench_highway_measures_ours_and_stock():
    proc = run_cli(
        "bench",
        "highway",
        "--env",
        "merge",
        "--seconds",
        "0.3",
        "--compare-episodes",
        "1",
        "--compare-steps",
        "30",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads(proc.stdout.strip().splitlines()[-1])["scenarios"]
    assert row["scenario"] == "merge" and row["reference_id"] == "merge-v0"
    assert row["navtactic_steps_per_s"] > 0 and row["stock_steps_per_s"] > 0 and row["reference_steps_per_s"] > 0
    fast = row["fast_path"]
    assert fast["steps"] == 30 and fast["first_difference_at_step"] is None and fast["max_position_diff_m"] == 0
    assert fast["fast_path_steps_per_s"] > 0 and fast["stock_path_steps_per_s"] > 0
    assert row["fast_steps_per_s"] is None and row["speedup"] is None  # the batched simulator has no merge
    assert_clean_error(run_cli("bench", "highway", "--compare-episodes", "-1"), 2, "--compare-episodes")
    assert_clean_error(run_cli("bench", "highway", "--batch", "0"), 2, "--batch")
    assert_clean_error(run_cli("bench", "highway", "--env", "autobahn"), 2, "unknown highway scenario")


def test_bench_highway_measures_the_batched_simulator():
    proc = run_cli(
        "bench",
        "highway",
        "--env",
        "highway-fast",
        "--seconds",
        "0.3",
        "--batch",
        "8",
        "--compare-episodes",
        "1",
        "--compare-steps",
        "25",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads(proc.stdout.strip().splitlines()[-1])["scenarios"]
    assert row["batch"] == 8 and row["fast_steps_per_s"] > 0 and row["stock_steps_per_s"] > 0
    assert row["speedup"] == row["fast_steps_per_s"] / row["stock_steps_per_s"]
    assert row["batched"]["steps"] == 25 and row["batched"]["first_event_difference_at_step"] is None
    assert row["max_position_diff_m"] == row["batched"]["max_position_diff_m"] <= 1e-6
