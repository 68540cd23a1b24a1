"""Cells of a batch: a scenario expanded into one run per policy x swept values x training seed, and cache keys.

A cell's training inputs (level, environment, algo, options, budget, training seed) are resolved into
one JSON-able dict whose hash is the *training key*: the trained policy is cached under it, so a changed
option retrains and an unchanged one does not. Before a batch runs, the runner's preflight adds the
learner's resolved configuration (``train["resolved"]``: its defaults under the options, its NEAT config
text, its highway-env config), which then stands for the options in the key: a changed default retrains,
and a default given explicitly does not. The *cell key* hashes the training key with the
evaluation settings: changing the evaluation episodes re-evaluates without retraining.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import asdict, dataclass
from typing import Any

from navtactic import registry
from navtactic.batch.schema import ScenarioFile, set_dotted, sweep_values
from navtactic.level import Learner, Level

KEY_LENGTH = 16


def digest(data: Any) -> str:
    """A stable hash of JSON-able ``data`` (keys sorted, no whitespace): the first 16 hex digits of sha256."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:KEY_LENGTH]


@dataclass(frozen=True)
class Cell:
    """One run of a batch: a policy with its swept values and its training seed, trained then evaluated."""

    scenario: str
    experiment: str
    level: str
    policy: str
    algo: str
    params: dict
    """The swept values of this cell, by sweep key (``"options.hidden"``), in the order of the file."""
    seed: int | None
    """The training seed (None: a baseline, which trains nothing)."""
    train: dict | None
    """The resolved training inputs (None: a baseline)."""
    evaluation: dict
    """The resolved evaluation inputs (for a baseline also everything that defines it)."""
    anchor: str | None = None

    @property
    def train_key(self) -> str | None:
        return None if self.train is None else digest(training_identity(self.train))

    @property
    def key(self) -> str:
        return digest({"train": self.train_key, "evaluation": self.evaluation})

    @property
    def label(self) -> str:
        """The policy and its swept values, as a table shows them."""
        return self.policy + "".join(f" {short_key(k)}={format_value(v)}" for k, v in self.params.items())

    def training(self) -> dict:
        """:attr:`train` of a cell that trains (a baseline's cell has none)."""
        if self.train is None:
            raise ValueError(f"{self.experiment}/{self.policy} is a baseline's cell, which trains nothing")
        return self.train

    def to_dict(self) -> dict:
        return {**asdict(self), "train_key": self.train_key, "key": self.key}

    @classmethod
    def from_dict(cls, data: dict) -> Cell:
        return cls(**{k: v for k, v in data.items() if k not in ("train_key", "key")})


def training_identity(train: dict) -> dict:
    """What determines the trained policy of training inputs ``train``: once the preflight has added the
    learner's resolved configuration, that replaces the options as given (so two ways of giving one
    configuration, such as a default given explicitly, train once)."""
    return train if "resolved" not in train else {k: v for k, v in train.items() if k != "options"}


def short_key(key: str) -> str:
    """A sweep key without its section (``options.hidden.0`` -> ``hidden.0``), as labels show it."""
    return key.split(".", 1)[1] if "." in key else key


def format_value(value: Any) -> str:
    if isinstance(value, list | dict):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def _neat_set(values: dict) -> list[str]:
    return sorted(f"{k}={v}" for k, v in values.items())


def resolve_train(
    level: Level, env: dict, learner: Learner, budget: int | None, options: dict, neat: dict, seed: int
) -> dict:
    """The training inputs of one run as one dict: what determines the trained policy, and nothing else (a
    policy's ``neat`` table is its learner's ``neat_set`` option)."""
    options = copy.deepcopy(options)
    if neat:
        options["neat_set"] = _neat_set(neat)
    return level.train_inputs(env, learner, budget, options, seed)


def expand(scenario: ScenarioFile) -> list[Cell]:
    """Every cell of ``scenario``: experiments and policies in file order, the cartesian product of their
    sweeps, then the training seeds (a baseline runs once). A policy ``trained_in`` another gives one cell per
    cell of that policy: its training inputs, evaluated in this experiment's environment."""
    cells: list[Cell] = []
    for ename, exp in scenario.experiments.items():
        for pname in exp.policies:
            cells.extend(_policy_cells(scenario, ename, pname))
    return cells


def _policy_cells(scenario: ScenarioFile, ename: str, pname: str) -> list[Cell]:
    exp = scenario.experiments[ename]
    pol = exp.policies[pname]
    level = registry.level(exp.level)
    learner = level.learner(pol.algo)
    env_base = exp.env.model_dump(by_alias=True)
    eval_settings = exp.eval.model_dump()
    sweeps = {**exp.sweep, **pol.sweep}
    keys = list(sweeps)
    grids = [sweep_values(sweeps[k]) for k in keys]
    where = f"{scenario.name}: experiments.{ename}.policies.{pname}"
    cells: list[Cell] = []
    for combo in itertools.product(*grids):
        params = dict(zip(keys, combo, strict=True))
        env = copy.deepcopy(env_base)
        options, neat, budget = copy.deepcopy(pol.options), copy.deepcopy(pol.neat), pol.budget
        for key, value in params.items():
            section, _, rest = key.partition(".")
            if section == "env":
                set_dotted(env, "from" if rest == "from_" else rest, value, where)
            elif section == "options":
                set_dotted(options, rest, value, where)
            elif section == "neat":
                neat[rest] = value
            else:
                budget = value
        if pol.trained_in is not None:  # the source's trained policies, driven in this experiment's environment
            there = level.evaluation_environment(env)
            for src in _policy_cells(scenario, pol.trained_in.experiment, pol.trained_in.policy):
                cells.append(
                    Cell(
                        scenario.name,
                        ename,
                        exp.level,
                        pname,
                        pol.algo,
                        {**src.params, **params},
                        src.seed,
                        src.train,
                        {**eval_settings, "env": there},
                        pol.anchor,
                    )
                )
            continue
        if not learner.trains:
            base = level.baseline_inputs(env, pol.algo)
            cells.append(
                Cell(
                    scenario.name,
                    ename,
                    exp.level,
                    pname,
                    pol.algo,
                    params,
                    None,
                    None,
                    {"baseline": base, **eval_settings},
                    pol.anchor,
                )
            )
            continue
        for seed in pol.seeds or exp.seeds:
            train = resolve_train(level, env, learner, budget, options, neat, seed)
            cells.append(
                Cell(
                    scenario.name,
                    ename,
                    exp.level,
                    pname,
                    pol.algo,
                    params,
                    seed,
                    train,
                    dict(eval_settings),
                    pol.anchor,
                )
            )
    return cells


def unique(cells: list[Cell]) -> list[Cell]:
    """The cells with distinct keys, first ones kept (two policy entries that resolve to the same run run once)."""
    seen: set[str] = set()
    out = []
    for c in cells:
        if c.key not in seen:
            seen.add(c.key)
            out.append(c)
    return out


__all__ = ["Cell", "digest", "expand", "unique", "resolve_train"]
