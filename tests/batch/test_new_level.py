"""A level added from outside navtactic runs through the scenario schema, the batch runner and the report
with no edit in navtactic.batch: one Level subclass and its learners, registered."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pytest
from pydantic import Field

from navtactic import registry
from navtactic.artifacts import atomic_write_json, read_json, write_sidecar
from navtactic.batch.runner import run_batch
from navtactic.errors import NavtacticError
from navtactic.level import Learner, Level, Settings, flag
from navtactic.options import Options, number


class CoinEnv(Settings):
    bias: Annotated[float, Field(ge=0, le=1)] = 0.7
    """The chance of heads."""


class CoinEval(Settings):
    episodes: Annotated[int, Field(gt=0)] = 40
    seed: Annotated[int, Field(ge=0)] = 0


class GuessOptions(Options):
    threshold: Annotated[int | float, number(least=0, most=1)] = 0.5


class Guess:
    """Calls heads when the bias it estimated in training exceeds its threshold."""

    kind = "guess"

    def __init__(self, heads: bool) -> None:
        self.heads = heads

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.full(len(np.atleast_1d(obs)), self.heads)

    def save(self, directory: Path) -> None:
        atomic_write_json(Path(directory) / "guess.json", {"heads": self.heads})


def train_guess(train: dict, out: Path) -> None:
    """Estimate the bias from ``budget`` flips drawn with the training seed."""
    opts = GuessOptions.resolve(train["options"], "guess")
    flips = np.random.default_rng(train["seed"]).random(train["flips"]) < train["bias"]
    policy = Guess(bool(flips.mean() > opts["threshold"]))
    policy.save(out)
    write_sidecar(out, kind="guess", config=opts, seed=train["seed"], metrics={}, extra={"level": "coin"})


def load_guess(directory: Path, sidecar: dict) -> Guess:
    return Guess(read_json(Path(directory) / "guess.json", "guess")["heads"])


class CoinLevel(Level):
    name = "coin"
    policy_level = "coin"
    env_model = CoinEnv
    eval_model = CoinEval
    metrics = [("accuracy", "calls right", flag("right"), True)]

    def train_inputs(self, env: dict, learner: Learner, budget: int | None, options: dict, seed: int) -> dict:
        return {
            "level": "coin",
            "bias": env["bias"],
            "algo": learner.name,
            "options": options,
            "flips": budget or 10,
            "seed": seed,
        }

    def baseline_inputs(self, env: dict, algo: str) -> dict:
        return {"level": "coin", "algo": algo, "bias": env["bias"]}

    def environments(self, task: dict) -> list[dict]:
        return [{"bias": task["bias"]}]

    def check_environment(self, environment: dict) -> None:
        if environment["bias"] == 0.5:
            raise NavtacticError("a fair coin cannot be called")

    def resolve(self, learner: Learner, train: dict) -> dict:
        return {"options": learner.options.resolve(train["options"], learner.name)}

    def train(self, learner: Learner, train: dict, out: Path, resume: bool = False) -> None:
        learner.train(train, out)

    def evaluate(
        self,
        learner: Learner,
        seed: int | None,
        train: dict | None,
        evaluation: dict,
        policy: Any,
        sidecar: dict | None,
    ) -> list[dict]:
        bias = (train or evaluation["baseline"])["bias"]
        heads = np.random.default_rng(evaluation["seed"]).random(evaluation["episodes"]) < bias
        calls = policy.act(heads) if policy is not None else np.ones(len(heads), dtype=bool)
        return [{"episode": i, "right": bool(c == h)} for i, (c, h) in enumerate(zip(calls, heads, strict=True))]


@pytest.fixture(scope="module")
def coin() -> CoinLevel:
    level = registry.levels().get("coin") or registry.register_level(CoinLevel())
    for entry in (
        Learner("coin", "heads", "baseline", "always heads"),
        Learner("coin", "guess", "learner", "estimates the bias", GuessOptions, "flips", train_guess, load_guess),
    ):
        if entry.name not in level.table:
            registry.register(entry)
    return level


SCENARIO = """
name = "coins"

[experiments.biased]
level = "coin"
seeds = [0, 1, 2]
env = {{ bias = {bias} }}

[experiments.biased.policies.heads]
algo = "heads"

[experiments.biased.policies.guess]
algo = "guess"
budget = 20
options = {{ {options} }}
"""


def test_a_registered_level_runs_through_the_batch_and_its_report(coin, tmp_path):
    path = tmp_path / "coins.toml"
    path.write_text(SCENARIO.format(bias=0.2, options="threshold = 0.5"), encoding="utf-8")
    out = tmp_path / "out"
    r = run_batch([path], out, backend="inline", progress=False)
    assert (r["cells"], r["ran"]) == (4, 4)
    summary = (out / "summary.csv").read_text(encoding="utf-8")
    heads = [line for line in summary.splitlines() if ",heads," in line and ",accuracy," in line]
    guess = [line for line in summary.splitlines() if ",guess," in line and ",accuracy," in line]
    assert len(heads) == len(guess) == 1 and ",3,40,accuracy," in guess[0]  # three seeds of 40 calls
    assert float(guess[0].split(",accuracy,")[1].split(",")[0]) > float(heads[0].split(",accuracy,")[1].split(",")[0])
    assert "## coins / biased (coin)" in (out / "summary.md").read_text(encoding="utf-8")
    assert len(list((out / "policies").iterdir())) == 3
    assert run_batch([path], out, backend="inline", progress=False)["ran"] == 0


@pytest.mark.parametrize(
    ("bias", "options", "words"),
    [
        (0.2, "thresh = 0.5", "guess does not take the option(s) thresh"),
        (0.2, "threshold = 2", "guess option threshold must be from 0 to 1, not 2"),
        (0.5, "threshold = 0.5", "key 'experiments.biased.env': a fair coin cannot be called"),
        (1.5, "threshold = 0.5", "experiments.biased.env.bias"),
    ],
)
def test_a_registered_levels_bad_input_is_one_sentence_before_anything_runs(coin, tmp_path, bias, options, words):
    path = tmp_path / "coins.toml"
    path.write_text(SCENARIO.format(bias=bias, options=options), encoding="utf-8")
    with pytest.raises(NavtacticError) as exc:
        run_batch([path], tmp_path / "out", backend="inline", progress=False)
    assert words in str(exc.value) and not (tmp_path / "out").exists()


def test_a_level_and_its_learners_are_registered_once(coin):
    with pytest.raises(NavtacticError, match="already a level 'coin'"):
        registry.register_level(CoinLevel())
    with pytest.raises(NavtacticError, match="already has a learner 'heads'"):
        registry.register(Learner("coin", "heads", "baseline", "again"))
    assert json.loads(json.dumps(registry.names("coin"))) == ["heads", "guess"]
