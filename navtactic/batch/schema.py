"""Scenario files: the TOML schema of a batch run (pydantic models), sweeps, and errors that name file and key.

A scenario file holds a ``name`` and one or more experiments, each of one level::

    name = "quickstart"

    [experiments.grid]
    level = "grid"                      # grid, highway, corridor or navigation
    seeds = [0, 1, 2]                   # training seeds
    env = { train_grids = 500, test_grids = 250 }
    eval = { split = "test" }

    [experiments.grid.policies.dqn]
    algo = "dqn"
    budget = 300                        # dqn: updates, dqn-thesis: epochs, neat*: generations, highway: steps
    options = { hidden = [64, 64] }     # learner options (those of --set)
    neat = { "GridGenome.node_add_prob" = 0.05 }   # neat*: neat-python config values (those of --neat-set)

    [experiments.grid.policies.dqn.sweep]
    "options.hidden" = [[64], [64, 64]]            # a list of values ...
    "options.lr" = { start = 0.001, stop = 0.003, step = 0.001 }   # ... or a range (stop included)

An experiment's own ``sweep`` table sweeps its environment (``"env.settings.vehicles_density" = [1.0,
1.5]``); a policy's sweeps its ``options`` (a whole number indexes a list: ``"options.hidden.0"``),
``neat`` values and ``budget``. Every combination is a run (the cartesian product), for every
training seed; a baseline runs once per combination.

A wall-time budget is the option ``minutes`` (the learners' ``--minutes``): the clock stops training, and
``budget`` (or the learner's default) is then only a cap, e.g. ``budget = 3000000, options = { minutes = 30 }``
for SAC. It is part of the training key, so the same minutes on another machine reuse the policy.

The environment of each level (``env``) and its evaluation (``eval``):

- grid: ``grid_size``, ``walls``, ``minus``, ``plus``, ``reward``, ``train_grids``, ``test_grids``,
  ``split_seed``; eval ``split`` (test, train, all), ``episodes`` (grids drawn from it), ``seed``.
- highway: ``scenario`` (highway-fast, highway, exit, merge), ``settings`` (highway-env config),
  ``simulator`` (where learners train and are evaluated: ``stock`` highway-env or ``batched``, its
  batched simulator; the baselines read highway-env's road and always drive stock highway-env); eval
  ``episodes``, ``seed`` (the block of evaluation seeds, the same for every policy).
- corridor: ``net``, ``from``, ``to`` (a route on a SUMO network), ``settings``, ``simulator`` (as highway);
  eval as highway.
- navigation: ``net``, ``from``, ``to``, ``metric`` (time, length), ``closures``, ``vclass``; eval
  ``random_queries`` (more queries between random edges), ``seed``. Policies: astar, alt, dijkstra,
  qlearning (budget: epochs).

A highway or corridor policy can be evaluated where it was not trained: ``trained_in = { experiment =
"highway", policy = "ppo" }`` (with the same ``algo`` and nothing else) drives the policies that policy
trained, one per training seed, in this experiment's environment: its road, traffic and simulator, with
the policy's own action, observation and decision frequency.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from navtactic.batch.anchors import ANCHORS
from navtactic.errors import NavtacticError
from navtactic.seeding import MAX_SEED

GRID_ALGOS = {
    "dqn": "updates",
    "dqn-thesis": "epochs",
    "neat": "generations",
    "neat-thesis": "generations",
    "hyperneat": "generations",
    "astar": None,
}
"""Grid policies and the option their ``budget`` sets (``astar``: the A* oracle, nothing to train)."""
HIGHWAY_ALGOS = {
    "sac": "steps",
    "td3": "steps",
    "ppo": "steps",
    "dqn": "steps",
    "dqn-meta": "steps",
    "neat": "generations",
    "idm": None,
    "lane": None,
}
"""Highway policies and what their ``budget`` counts (``idm``, ``lane``: baselines, nothing to train)."""
NAVIGATION_ALGOS = {"astar": None, "alt": None, "dijkstra": None, "qlearning": "epochs"}
"""Navigation routers: exact searches (nothing to train) and the thesis's tabular Q-learning router
(``budget``: its training epochs; options: gamma, max_steps, discount)."""
QLEARNING_OPTIONS = {"gamma", "max_steps", "discount", "epochs"}
BASELINES = {"astar", "idm", "lane", "alt", "dijkstra"}
SWEEP_SECTIONS = {"experiment": ("env",), "policy": ("options", "neat", "budget")}
MAX_RUNS = 10_000


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Range(Strict):
    """A sweep range: ``start``, ``start + step``, ... up to ``stop`` (included when it is reached)."""

    start: float
    stop: float
    step: float

    @model_validator(mode="after")
    def _check(self) -> Range:
        if not all(math.isfinite(v) for v in (self.start, self.stop, self.step)) or self.step == 0:
            raise ValueError("a range needs finite start and stop and a step other than 0")
        if (self.stop - self.start) / self.step < 0:
            raise ValueError(f"a range from {self.start:g} to {self.stop:g} by {self.step:g} holds no value")
        if (self.stop - self.start) / self.step > MAX_RUNS:
            raise ValueError(f"a range of more than {MAX_RUNS} values")
        return self

    def values(self) -> list[float | int]:
        n = int(math.floor((self.stop - self.start) / self.step + 1e-9)) + 1
        ints = all(float(v).is_integer() for v in (self.start, self.stop, self.step))
        out = [round(self.start + i * self.step, 12) for i in range(n)]
        return [int(v) for v in out] if ints else out


SweepValue = list[Any] | Range


class SweepKeyError(ValueError):
    """A semantic error at a key below the one being checked (``sub``: the rest of its dotted key)."""

    def __init__(self, sub: str, message: str) -> None:
        super().__init__(message)
        self.sub, self.message = sub, message


def flatten_sweep(table: dict, allowed: tuple[str, ...], where: str) -> dict[str, SweepValue]:
    """A sweep table (nested tables or dotted keys) as ``{"section.key": values}``; values are lists or ranges."""
    out: dict[str, Any] = {}

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, dict) and not ({"start", "stop", "step"} & set(value)):
            if not value and prefix:
                raise SweepKeyError(prefix, "names no values")
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
            return
        section = prefix.split(".", 1)[0]
        if section not in allowed or ("." in prefix) == (section == "budget"):
            raise SweepKeyError(prefix, f"is not a key to sweep ({where})")
        if isinstance(value, dict):
            try:
                out[prefix] = Range.model_validate(value)
            except ValidationError as exc:
                err = exc.errors(include_url=False)[0]
                sub = ".".join([prefix, *map(str, err["loc"])])
                if err["type"] == "missing":
                    raise SweepKeyError(sub, "is missing from the range") from None
                if err["type"] == "extra_forbidden":
                    raise SweepKeyError(sub, "is not a key of a range (start, stop, step)") from None
                raise SweepKeyError(sub, "is a bad range: " + err["msg"].removeprefix("Value error, ")) from None
        elif isinstance(value, list):
            if not value:
                raise SweepKeyError(prefix, "is an empty sweep")
            out[prefix] = value
        else:
            raise SweepKeyError(prefix, f"needs a list of values or a {{start, stop, step}} range, not {value!r}")

    walk("", table)
    return out


def sweep_values(value: SweepValue) -> list:
    return value.values() if isinstance(value, Range) else list(value)


class TrainedIn(Strict):
    """Where a policy that trains nothing here was trained: an experiment and a policy of the same scenario."""

    experiment: str
    policy: str


class Policy(Strict):
    """One policy of an experiment: its learner, its budget and options, and what of them to sweep."""

    algo: str
    budget: Annotated[int, Field(gt=0)] | None = None
    options: dict[str, Any] = Field(default_factory=dict)
    neat: dict[str, str | int | float | bool] = Field(default_factory=dict)
    seeds: list[Annotated[int, Field(ge=0, le=MAX_SEED)]] | None = Field(default=None, min_length=1)
    anchor: str | None = None
    """A thesis figure to quote beside this policy (see navtactic.batch.report.ANCHORS)."""
    sweep: dict[str, Any] = Field(default_factory=dict)
    """As written; :func:`parse_scenario` replaces it by its flattened form (``{"options.lr": [...]}``)."""
    trained_in: TrainedIn | None = None
    """Evaluate the policies trained by another policy of the scenario here, in this experiment's
    environment, instead of training one (a highway or corridor policy, same algo; nothing else given)."""


class EvalGrid(Strict):
    split: Literal["test", "train", "all"] = "test"
    episodes: Annotated[int, Field(gt=0)] | None = None
    """Grids to evaluate on, drawn from the split with ``seed`` (none: every grid of the split)."""
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0


class EvalHighway(Strict):
    episodes: Annotated[int, Field(gt=0)] = 10
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0
    """Which block of evaluation seeds (the same block for every policy)."""


class GridEnv(Strict):
    grid_size: Annotated[int, Field(ge=3, le=12)] = 6
    walls: Annotated[int, Field(ge=0)] = 1
    minus: Annotated[int, Field(ge=0)] = 1
    plus: Annotated[int, Field(ge=1)] = 1
    reward: Literal["thesis", "steps"] = "thesis"
    train_grids: Annotated[int, Field(gt=0)] = 7500
    test_grids: Annotated[int, Field(ge=0)] = 2500
    split_seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0


class HighwayEnv(Strict):
    scenario: Literal["highway-fast", "highway", "exit", "merge"] = "highway-fast"
    settings: dict[str, Any] = Field(default_factory=dict)
    """highway-env config keys on top of the scenario's (those of --env-set)."""
    simulator: Literal["stock", "batched"] = "stock"


class CorridorEnv(Strict):
    net: str = "A10KW"
    from_: str = Field("290296351", alias="from")
    to: str = "264308373"
    settings: dict[str, Any] = Field(default_factory=dict)
    simulator: Literal["stock", "batched"] = "stock"

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class NavigationEnv(Strict):
    net: str
    from_: str = Field(alias="from")
    to: str
    metric: Literal["time", "length"] = "time"
    closures: list[str] = Field(default_factory=list)
    """Closed edges, lanes (``EDGE_INDEX``) or junctions (``junction:ID``)."""
    vclass: str = "passenger"

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class EvalNavigation(Strict):
    random_queries: Annotated[int, Field(ge=0, le=10_000)] = 0
    """Routing queries between random edges, drawn with ``seed``, after the one from ``from`` to ``to``."""
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0


class _Experiment(Strict):
    seeds: list[Annotated[int, Field(ge=0, le=MAX_SEED)]] = Field(default_factory=lambda: [0, 1, 2], min_length=1)
    policies: dict[str, Policy] = Field(min_length=1)
    sweep: dict[str, Any] = Field(default_factory=dict)
    description: str = ""


class GridExperiment(_Experiment):
    level: Literal["grid"]
    env: GridEnv = Field(default_factory=GridEnv)
    eval: EvalGrid = Field(default_factory=EvalGrid)
    ALGOS: ClassVar[dict] = GRID_ALGOS


class HighwayExperiment(_Experiment):
    level: Literal["highway"]
    env: HighwayEnv = Field(default_factory=HighwayEnv)
    eval: EvalHighway = Field(default_factory=EvalHighway)
    ALGOS: ClassVar[dict] = HIGHWAY_ALGOS


class CorridorExperiment(_Experiment):
    level: Literal["corridor"]
    env: CorridorEnv = Field(default_factory=CorridorEnv)
    eval: EvalHighway = Field(default_factory=EvalHighway)
    ALGOS: ClassVar[dict] = HIGHWAY_ALGOS


class NavigationExperiment(_Experiment):
    level: Literal["navigation"]
    env: NavigationEnv
    eval: EvalNavigation = Field(default_factory=EvalNavigation)
    ALGOS: ClassVar[dict] = NAVIGATION_ALGOS


Experiment = Annotated[
    GridExperiment | HighwayExperiment | CorridorExperiment | NavigationExperiment, Field(discriminator="level")
]
LEVELS = ("grid", "highway", "corridor", "navigation")


class Scenario(Strict):
    """A whole scenario file: its name and its experiments."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=80)]
    description: str = ""
    experiments: dict[Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")], Experiment] = Field(min_length=1)


def _loc(loc: tuple) -> str:
    """A pydantic error location as a dotted key, without the union tags and internal names pydantic adds."""
    cleaned = []
    for i, p in enumerate(loc):
        if i == 2 and loc[0] == "experiments" and p in LEVELS:
            continue
        if isinstance(p, str) and (p.startswith("function-") or p in ("list[any]", "Range", "constrained-int")):
            continue
        cleaned.append(str(p))
    return ".".join(cleaned) or "(top level)"


def describe_error(path: Path | str, exc: ValidationError) -> str:
    """The first validation error as one sentence naming the file, the key and what was expected."""
    err = exc.errors(include_url=False)[0]
    key = _loc(tuple(err["loc"]))
    kind, msg = err["type"], err["msg"]
    if kind == "extra_forbidden":
        return f"{path}: unknown key {key!r}."
    if kind == "missing":
        return f"{path}: key {key!r} is missing."
    if kind == "union_tag_invalid":
        tag = err.get("ctx", {}).get("tag")
        return f"{path}: key '{key}.level' names an unknown level {tag!r}; expected one of {', '.join(LEVELS)}."
    if kind == "union_tag_not_found":
        return f"{path}: key '{key}.level' is missing; expected one of {', '.join(LEVELS)}."
    msg = msg.removeprefix("Value error, ").rstrip(".")
    got = err.get("input")
    shown = "" if kind in ("value_error", "assertion_error") or isinstance(got, dict) else f" (got {got!r})"
    return f"{path}: key {key!r}: {msg[0].lower() + msg[1:]}{shown}."


def _semantics(scenario: Scenario, path: Path | str) -> Scenario:
    """What the models alone do not check: algos of the level, what baselines take, sweep keys and values;
    the sweeps flattened."""
    for ename, exp in scenario.experiments.items():
        base = f"experiments.{ename}"

        def fail(key: str, message: str) -> None:
            raise NavtacticError(f"{path}: key {key!r} {message}.")

        try:
            exp_sweep = flatten_sweep(exp.sweep, SWEEP_SECTIONS["experiment"], "an experiment sweeps env.KEY")
        except SweepKeyError as e:
            fail(f"{base}.sweep.{e.sub}".rstrip("."), e.message)
        env_fields = set(type(exp.env).model_fields)
        for key in exp_sweep:
            first = key.split(".")[1]
            if first == "from":
                first = "from_"
            if first not in env_fields:
                fail(
                    f"{base}.sweep.{key}",
                    f"sweeps a key the {exp.level} env does not have; keys: "
                    f"{', '.join(sorted(k.rstrip('_') for k in env_fields))}",
                )
        object.__setattr__(exp, "sweep", exp_sweep)
        for pname, p in exp.policies.items():
            pkey = f"{base}.policies.{pname}"
            if p.algo not in exp.ALGOS:
                fail(
                    f"{pkey}.algo",
                    f"names an unknown {exp.level} policy {p.algo!r}; expected one of {', '.join(exp.ALGOS)}",
                )
            if p.algo in BASELINES:
                for field in ("budget", "options", "neat", "sweep"):
                    if getattr(p, field):
                        fail(f"{pkey}.{field}", f"is not taken by the baseline {p.algo}, which trains nothing")
            if p.trained_in is not None:
                _check_trained_in(scenario, exp, p, f"{pkey}.trained_in", fail)
            if p.anchor is not None and p.anchor not in ANCHORS:
                fail(f"{pkey}.anchor", f"names an unknown anchor {p.anchor!r}; expected one of {', '.join(ANCHORS)}")
            if exp.level == "navigation" and set(p.options) - QLEARNING_OPTIONS:
                fail(
                    f"{pkey}.options",
                    f"holds {', '.join(sorted(set(p.options) - QLEARNING_OPTIONS))}, which "
                    f"qlearning does not take; it takes {', '.join(sorted(QLEARNING_OPTIONS))}",
                )
            if p.neat and "neat" not in p.algo:
                fail(f"{pkey}.neat", f"holds neat-python values, which only neat learners take, not {p.algo}")
            try:
                pol_sweep = flatten_sweep(
                    p.sweep, SWEEP_SECTIONS["policy"], "a policy sweeps options.KEY, neat.KEY or budget"
                )
            except SweepKeyError as e:
                fail(f"{pkey}.sweep.{e.sub}".rstrip("."), e.message)
            if "workers" in p.options or "options.workers" in pol_sweep:
                fail(
                    f"{pkey}.options.workers",
                    "is not an option of a batch: each cell runs in one process, and "
                    "navtactic run --workers runs cells side by side",
                )
            for key, values in pol_sweep.items():
                if key == "budget" and not all(
                    isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in sweep_values(values)
                ):
                    fail(f"{pkey}.sweep.budget", "takes positive whole numbers")
            object.__setattr__(p, "sweep", pol_sweep)
            runs = math.prod(len(sweep_values(v)) for v in {**exp_sweep, **pol_sweep}.values()) * (
                1 if p.algo in BASELINES else len(p.seeds or exp.seeds)
            )
            if runs > MAX_RUNS:
                fail(pkey, f"expands into {runs:,} runs, more than the {MAX_RUNS:,} a batch takes")
    return scenario


def _check_trained_in(scenario: Scenario, exp, p: Policy, key: str, fail: Callable[[str, str], None]) -> None:
    """A policy evaluated where it was not trained: a trained highway or corridor policy of the same scenario,
    of the same algo, which this policy does not configure again."""
    t = p.trained_in
    if exp.level not in ("highway", "corridor"):
        fail(
            key,
            f"evaluates a policy trained elsewhere, which {exp.level} experiments do not; highway and "
            "corridor experiments do",
        )
    for field in ("budget", "options", "neat", "sweep", "seeds"):
        if getattr(p, field):
            fail(
                f"{key.rsplit('.', 1)[0]}.{field}",
                f"is not taken with trained_in: the policy is trained by "
                f"experiments.{t.experiment}.policies.{t.policy}",
            )
    source_exp = scenario.experiments.get(t.experiment)
    if source_exp is None:
        fail(
            f"{key}.experiment",
            f"names an experiment {t.experiment!r} the scenario does not hold; it holds "
            f"{', '.join(scenario.experiments)}",
        )
    if source_exp.level not in ("highway", "corridor"):
        fail(f"{key}.experiment", f"names a {source_exp.level} experiment; a highway or corridor one was expected")
    source = source_exp.policies.get(t.policy)
    if source is None:
        fail(
            f"{key}.policy",
            f"names a policy {t.policy!r} that experiments.{t.experiment} does not hold; it holds "
            f"{', '.join(source_exp.policies)}",
        )
    if source.algo in BASELINES or source.trained_in is not None:
        fail(f"{key}.policy", f"names {t.policy!r}, which trains nothing there")
    if source.algo != p.algo:
        fail(
            f"{key.rsplit('.', 1)[0]}.algo",
            f"is {p.algo!r}, but experiments.{t.experiment}.policies.{t.policy} trains {source.algo!r}",
        )


def parse_scenario(data: Any, path: Path | str = "<scenario>") -> Scenario:
    """A scenario from parsed TOML; bad content is one NavtacticError naming ``path`` and the key."""
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise NavtacticError(describe_error(path, exc)) from None
    return _semantics(scenario, path)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    if not path.is_file():
        raise NavtacticError(f"scenario file {path} does not exist.")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise NavtacticError(f"{path} is not a text file.") from None
    except tomllib.TOMLDecodeError as exc:
        raise NavtacticError(f"{path} is not valid TOML: {str(exc).rstrip('.')}.") from None
    return parse_scenario(data, path)
