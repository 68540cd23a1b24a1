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


def test_eval_takes_env_settings_as_train_does():
    """``--env-set`` changes the road it evaluates on: lane keeping on highway-fast cut to 2 s drives 50 m at its
    25 m/s in every episode that it survives, and no reward weight changes what it counts."""
    args = ["tactical", "eval", "--baseline", "lane", "--env", "highway-fast", "--episodes", "3", "--json"]
    plain = json.loads(run_cli(*args).stdout.strip().splitlines()[-1])
    short = run_cli(*args, "--env-set", "duration=2", "--env-set", "collision_cost=0")
    assert short.returncode == 0, short.stderr
    got = json.loads(short.stdout.strip().splitlines()[-1])
    assert plain["mean_progress_m"] > 100 and got["mean_progress_m"] == pytest.approx(50.0)
    assert got["collision_rate"] == 0 and got["mean_return"] > 0
    assert_clean_error(run_cli(*args, "--env-set", "progress_floor=2"), 2, "progress_floor")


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
