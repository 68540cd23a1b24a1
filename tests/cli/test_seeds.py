"""Every seed option of the CLI takes a whole number from 0 to MAX_SEED: anything else is one sentence, exit 2."""

from __future__ import annotations

import json

import pytest

from navtactic.seeding import MAX_SEED
from tests.conftest import assert_clean_error, run_cli

SEEDED = {
    "grid train --seed": ["grid", "train", "--algo", "dqn", "--out", "{out}", "--seed"],
    "grid train --split-seed": ["grid", "train", "--algo", "dqn", "--out", "{out}", "--split-seed"],
    "tactical train --seed": [
        "tactical",
        "train",
        "--algo",
        "sac",
        "--env",
        "highway-fast",
        "--out",
        "{out}",
        "--seed",
    ],
    "tactical eval --seed": ["tactical", "eval", "--baseline", "idm", "--env", "highway-fast", "--seed"],
    "bench neat-eval --seed": ["bench", "neat-eval", "--seed"],
    "bench routing --seed": ["bench", "routing", "detour", "--seed"],
    "bench qlearning --seed": ["bench", "qlearning", "detour", "--seed"],
    "route --seed": ["route", "detour", "--from", "a", "--to", "out", "--algo", "qlearning", "--seed"],
    "drive --seed": ["drive", "detour", "--from", "a", "--to", "out", "--out", "{out}", "--seed"],
}
"""Each command with a seed option, the option last (its value follows)."""


@pytest.mark.parametrize("value", [-1, -49650, MAX_SEED + 1])
@pytest.mark.parametrize("command", SEEDED)
def test_every_seed_option_refuses_a_seed_out_of_range(tmp_path, command, value):
    out = tmp_path / "out"
    args = [str(out) if a == "{out}" else a for a in SEEDED[command]]
    option = args[-1]
    assert_clean_error(run_cli(*args, str(value)), 2, option, "whole number from 0 to 2,147,483,647", str(value))
    assert not out.exists()


def test_the_largest_seed_is_taken():
    proc = run_cli("route", "detour", "--from", "a", "--to", "out", "--algo", "qlearning", "--seed", MAX_SEED, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["edges"] == ["a", "b", "c", "out"]


def test_the_largest_evaluation_seed_block_runs_beyond_numpys_legacy_range():
    """Episode seeds EVAL_SEED_BASE + seed * episodes + i pass 2**32 here: highway-env takes them."""
    proc = run_cli(
        "tactical",
        "eval",
        "--baseline",
        "lane",
        "--env",
        "highway-fast",
        "--episodes",
        "2",
        "--seed",
        MAX_SEED,
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["episodes"] == 2
