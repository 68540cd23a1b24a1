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

from navtactic.batch.schema import BASELINES, GRID_ALGOS, HIGHWAY_ALGOS, Scenario, sweep_values
from navtactic.errors import NavtacticError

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


def _set(target: dict, dotted: str, value: Any, where: str) -> None:
    """Set ``target[a][b] = value`` for ``dotted = "a.b"``, creating tables on the way; a whole number
    indexes a list (``"hidden.0"``: the first hidden layer of the list the policy gives)."""
    parts = dotted.split(".")
    node: Any = target
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise NavtacticError(
                    f"{where}: sweep key {dotted!r} indexes a list of {len(node)} values with {part!r}."
                )
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            raise NavtacticError(
                f"{where}: sweep key {dotted!r} goes into {node!r}, which is neither a table nor a list."
            )


def _neat_set(values: dict) -> list[str]:
    return sorted(f"{k}={v}" for k, v in values.items())


def resolve_train(level: str, env: dict, algo: str, budget: int | None, options: dict, neat: dict, seed: int) -> dict:
    """The training inputs of one run as one dict: what determines the trained policy, and nothing else."""
    options = copy.deepcopy(options)
    if neat:
        options["neat_set"] = _neat_set(neat)
    if level == "navigation":
        if budget is not None:
            options["epochs"] = budget
        return {"level": "navigation", **navigation_task(env), "algo": algo, "options": options, "seed": seed}
    if level == "grid":
        if budget is not None:
            options[GRID_ALGOS[algo]] = budget
        split = {k: env[k] for k in ("train_grids", "test_grids", "split_seed")}
        spec = {k: env[k] for k in ("grid_size", "walls", "minus", "plus", "reward")}
        return {"level": "grid", "spec": spec, "split": split, "algo": algo, "options": options, "seed": seed}
    return {
        "level": "highway",
        **highway_task(level, env),
        "algo": algo,
        "options": options,
        "steps": budget,
        "seed": seed,
    }


def highway_task(level: str, env: dict) -> dict:
    """The highway scenario, its config overrides and the simulator of a highway or corridor experiment."""
    overrides = copy.deepcopy(env.get("settings", {}))
    if level == "corridor":
        overrides["route"] = {"net": env["net"], "from": env["from"], "to": env["to"]}
        return {"scenario": "corridor", "overrides": overrides, "simulator": env["simulator"]}
    return {"scenario": env["scenario"], "overrides": overrides, "simulator": env["simulator"]}


def navigation_task(env: dict) -> dict:
    """The network, route end points, metric, closures and vehicle class of a navigation experiment."""
    return {
        "net": env["net"],
        "from": env["from"],
        "to": env["to"],
        "metric": env["metric"],
        "closures": sorted(env["closures"]),
        "vclass": env["vclass"],
    }


def expand(scenario: Scenario) -> list[Cell]:
    """Every cell of ``scenario``: experiments and policies in file order, the cartesian product of their
    sweeps, then the training seeds (a baseline runs once). A policy ``trained_in`` another gives one cell per
    cell of that policy: its training inputs, evaluated in this experiment's environment."""
    cells: list[Cell] = []
    for ename, exp in scenario.experiments.items():
        for pname in exp.policies:
            cells.extend(_policy_cells(scenario, ename, pname))
    return cells


def _policy_cells(scenario: Scenario, ename: str, pname: str) -> list[Cell]:
    exp = scenario.experiments[ename]
    pol = exp.policies[pname]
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
                _set(env, "from" if rest == "from_" else rest, value, where)
            elif section == "options":
                _set(options, rest, value, where)
            elif section == "neat":
                neat[rest] = value
            else:
                budget = value
        if pol.trained_in is not None:  # the source's trained policies, driven in this experiment's environment
            task = highway_task(exp.level, env)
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
                        {**eval_settings, "env": task},
                        pol.anchor,
                    )
                )
            continue
        if pol.algo in BASELINES:
            if exp.level == "navigation":
                base = {"level": "navigation", "algo": pol.algo, **navigation_task(env)}
            elif exp.level == "grid":
                base = {
                    "level": "grid",
                    "algo": pol.algo,
                    "spec": {k: env[k] for k in ("grid_size", "walls", "minus", "plus", "reward")},
                    "split": {k: env[k] for k in ("train_grids", "test_grids", "split_seed")},
                }
            else:  # the drivers read highway-env's road: they drive stock highway-env whatever learners use
                base = {"level": "highway", "algo": pol.algo, **highway_task(exp.level, env), "simulator": "stock"}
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
            train = resolve_train(exp.level, env, pol.algo, budget, options, neat, seed)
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


__all__ = ["Cell", "digest", "expand", "unique", "resolve_train", "HIGHWAY_ALGOS"]
