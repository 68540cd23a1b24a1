"""The bench commands through the real CLI: each measures both sides and checks their agreement; bad input is
one sentence. Tiny budgets: the figures are measured, never asserted."""

from __future__ import annotations

import json

import pytest

from tests.conftest import assert_clean_error, run_cli, wait_for_kernels


def test_bench_grid_json():
    proc = run_cli("bench", "grid", "--seconds", "0.05", "--batch", "512", "--json")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["batched_steps_per_s"] > 0 and got["gym_steps_per_s"] > 0
    assert got["ratio"] == pytest.approx(got["batched_steps_per_s"] / got["gym_steps_per_s"])


def test_bench_neat_eval_reports_agreement_with_neat_python():
    r = run_cli("bench", "neat-eval", "--genomes", "3", "--grids", "300", "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])
    # agreement is the test; the speed-up is a benchmark figure, measured, not asserted
    assert result["max_abs_diff"] <= 1e-9 and result["returns_equal"] is True
    assert result["hidden_nodes_max"] > 0 and result["disabled_links_max"] > 0 and result["genomes"] == 3


def test_bench_highway_measures_ours_and_stock():
    proc = run_cli(
        "bench",
        "highway",
        "--env",
        "merge",
        "--seconds",
        "0.05",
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
    wait_for_kernels()
    proc = run_cli(
        "bench",
        "highway",
        "--env",
        "highway-fast",
        "--seconds",
        "0.05",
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
