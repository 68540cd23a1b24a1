"""Scenario files: the TOML schema of a batch run (pydantic models), sweeps, and errors that name file and key.

A scenario file holds a ``name`` and one or more experiments, each of one level::

    name = "quickstart"

    [experiments.grid]
    level = "grid"                      # a level of navtactic.registry: grid, highway, corridor, navigation
    seeds = [0, 1, 2]                   # training seeds
    env = { train_grids = 500, test_grids = 250 }
    eval = { split = "test" }

    [experiments.grid.policies.dqn]
    algo = "dqn"
    budget = 300                        # what the learner counts: dqn updates, neat generations, sac steps, ...
    options = { hidden = [64, 64] }     # learner options (those of --set), checked against its options model
    neat = { "GridGenome.node_add_prob" = 0.05 }   # NEAT learners: neat-python config values (--neat-set)

    [experiments.grid.policies.dqn.sweep]
    "options.hidden" = [[64], [64, 64]]            # a list of values ...
    "options.lr" = { start = 0.001, stop = 0.003, step = 0.001 }   # ... or a range (stop included)

An experiment's own ``sweep`` table sweeps its environment (``"env.settings.vehicles_density" = [1.0,
1.5]``); a policy's sweeps its ``options`` (a whole number indexes a list: ``"options.hidden.0"``),
``neat`` values and ``budget``. Every combination is a run (the cartesian product), for every
training seed; a baseline runs once per combination.

Settings that several policies share stand once in a preset file, which holds ``[presets.NAME]`` tables of
policy settings (any key of a policy; a preset may name another with ``preset = "NAME"``). A scenario file
names its preset files with ``extends`` (a path relative to it, or a list of them), and a policy with
``preset = "NAME"`` is that preset's table deep-merged with its own keys: tables merge key by key, and the
policy's value wins (a swept key replaces either)::

    extends = "presets/thesis-neat.toml"      # [presets.default-column] neat = { ... }

    [experiments.grid.policies.neat-thesis]
    algo = "neat-thesis"
    preset = "default-column"
    neat = { "GridGenome.node_add_prob" = 0.05 }   # the preset's neat table, this one value replaced

A wall-time budget is the option ``minutes`` (the learners' ``--minutes``): the clock stops training, and
``budget`` (or the learner's default) is then only a cap, e.g. ``budget = 3000000, options = { minutes = 30 }``
for SAC. It is part of the training key, so the same minutes on another machine reuse the policy.

The levels, their learners, each learner's options with their defaults and what its budget counts are the
registry's (:mod:`navtactic.registry`; ``navtactic learners`` lists them); a policy's options are checked
against its learner's options model when the file is read, so a mistyped or ill-typed option is refused before
anything trains. An experiment's environment (``env``) and evaluation (``eval``) are its level's models: the
built-in levels' are in ``navtactic/grid/level.py`` (grid), ``navtactic/highway/level.py`` (highway,
corridor) and ``navtactic/nav/level.py`` (navigation).

On a level that drives policies trained elsewhere (highway, corridor), a policy can be evaluated where it
was not trained: ``trained_in = { experiment = "highway", policy = "ppo" }`` (with the same ``algo`` and
nothing else) drives the policies that policy trained, one per training seed, in this experiment's
environment: its road, traffic and simulator, with the policy's own action, observation and decision
frequency.

A scenario may name results folders whose trained policies it reuses (``reuse = ["../results/NAME/batch"]``,
paths relative to the file): as ``navtactic run --reuse`` does, a policy a folder holds under a cell's training
key (the same training inputs) is copied instead of trained, so a scenario can evaluate committed policies.
"""

from __future__ import annotations

import functools
import math
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, NoReturn, Union, cast

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from navtactic import registry
from navtactic.errors import OptionError, ScenarioError
from navtactic.level import Learner, Level, Seed, Settings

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


def set_dotted(target: dict, dotted: str, value: Any, where: str) -> None:
    """Set ``target[a][b] = value`` for ``dotted = "a.b"``, creating tables on the way; a whole number
    indexes a list (``"hidden.0"``: the first hidden layer of the list the policy gives)."""
    parts = dotted.split(".")
    node: Any = target
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ScenarioError(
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
            raise ScenarioError(
                f"{where}: sweep key {dotted!r} goes into {node!r}, which is neither a table nor a list."
            )


class TrainedIn(Strict):
    """Where a policy that trains nothing here was trained: an experiment and a policy of the same scenario."""

    experiment: str
    policy: str


class PolicySpec(Strict):
    """One policy of an experiment: its learner, its budget and options, and what of them to sweep."""

    algo: str
    budget: Annotated[int, Field(gt=0)] | None = None
    options: dict[str, Any] = Field(default_factory=dict)
    neat: dict[str, str | int | float | bool] = Field(default_factory=dict)
    seeds: list[Seed] | None = Field(default=None, min_length=1)
    anchor: str | None = None
    """A reference figure to quote beside this policy (one of its level's anchors)."""
    sweep: dict[str, Any] = Field(default_factory=dict)
    """As written; :func:`parse_scenario` replaces it by its flattened form (``{"options.lr": [...]}``)."""
    trained_in: TrainedIn | None = None
    """Evaluate the policies trained by another policy of the scenario here, in this experiment's
    environment, instead of training one (a level that drives policies trained elsewhere, same algo; nothing
    else given)."""


class _Experiment(Strict):
    seeds: list[Seed] = Field(default_factory=lambda: [0, 1, 2], min_length=1)
    policies: dict[str, PolicySpec] = Field(min_length=1)
    sweep: dict[str, Any] = Field(default_factory=dict)
    description: str = ""
    if TYPE_CHECKING:  # the fields :func:`_experiment_model` adds for each level
        level: str
        env: Settings
        eval: Settings


def _experiment_model(lv: Level) -> type[_Experiment]:
    """The model of an experiment of level ``lv``: its level tag, its level's env and eval models."""

    def field(model: type[BaseModel]) -> tuple:
        try:
            model()
        except ValidationError:  # the model has required keys: the table is required
            return (model, ...)
        return (model, Field(default_factory=model))

    tag: Any = Literal[lv.name]  # a type made at run time, for pydantic
    return create_model(
        f"{lv.name.title().replace('-', '')}Experiment",
        __base__=_Experiment,
        level=(tag, ...),
        env=field(lv.env_model),
        eval=field(lv.eval_model),
    )


class ScenarioFile(Strict):
    """A validated scenario file (``name``, ``description``, ``experiments``): an instance of the model that
    :func:`parse_scenario` builds on this class from the registry's levels."""

    if TYPE_CHECKING:  # the fields :func:`_scenario_model` adds
        name: str
        description: str
        reuse: list[str]
        experiments: dict[str, _Experiment]


@functools.lru_cache(maxsize=4)
def _scenario_model(names: tuple[str, ...]) -> type[ScenarioFile]:
    """The model of a whole scenario file over the levels ``names`` (built again when a level is registered)."""
    models = tuple(_experiment_model(registry.level(n)) for n in names)
    # types made at run time, for pydantic
    experiment: Any = Annotated[Union[models], Field(discriminator="level")]  # noqa: UP007 - a tuple of models
    key: Any = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")]
    name: Any = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=80)]
    return create_model(
        "ScenarioFile",
        __base__=ScenarioFile,
        name=(name, ...),
        description=(str, ""),
        reuse=(list[str], Field(default_factory=list)),
        experiments=(dict[key, experiment], Field(min_length=1)),
    )


def _level_names() -> tuple[str, ...]:
    return tuple(registry.levels())


def _loc(loc: tuple) -> str:
    """A pydantic error location as a dotted key, without the union tags and internal names pydantic adds."""
    cleaned = []
    for i, p in enumerate(loc):
        if i == 2 and loc[0] == "experiments" and p in _level_names():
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
        return f"{path}: key '{key}.level' names an unknown level {tag!r}; expected one of {', '.join(_level_names())}."
    if kind == "union_tag_not_found":
        return f"{path}: key '{key}.level' is missing; expected one of {', '.join(_level_names())}."
    msg = msg.removeprefix("Value error, ").rstrip(".")
    got = err.get("input")
    shown = "" if kind in ("value_error", "assertion_error") or isinstance(got, dict) else f" (got {got!r})"
    return f"{path}: key {key!r}: {msg[0].lower() + msg[1:]}{shown}."


def _semantics(scenario: ScenarioFile, path: Path | str) -> ScenarioFile:
    """What the models alone do not check: algos of the level, what baselines take, the learners' options,
    sweep keys and values; the sweeps flattened."""
    for ename, exp in scenario.experiments.items():
        base = f"experiments.{ename}"
        lv = registry.level(exp.level)

        def fail(key: str, message: str) -> NoReturn:
            raise ScenarioError(f"{path}: key {key!r} {message}.")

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
            if p.algo not in lv.table:
                fail(
                    f"{pkey}.algo",
                    f"names an unknown {exp.level} policy {p.algo!r}; expected one of {', '.join(lv.table)}",
                )
            entry = lv.learner(p.algo)
            if not entry.trains:
                for field in ("budget", "options", "neat", "sweep"):
                    if getattr(p, field):
                        fail(f"{pkey}.{field}", f"is not taken by the baseline {p.algo}, which trains nothing")
            if p.trained_in is not None:
                _check_trained_in(scenario, exp, p, f"{pkey}.trained_in", fail)
            if p.anchor is not None and p.anchor not in lv.anchors:
                known = f"expected one of {', '.join(lv.anchors)}" if lv.anchors else f"{exp.level} has none"
                fail(f"{pkey}.anchor", f"names an unknown anchor {p.anchor!r}; {known}")
            if p.neat and "neat_set" not in entry.options.model_fields:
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
            runs = math.prod(len(sweep_values(v)) for v in {**exp_sweep, **pol_sweep}.values()) * (
                1 if not entry.trains else len(p.seeds or exp.seeds)
            )
            if runs > MAX_RUNS:
                fail(pkey, f"expands into {runs:,} runs, more than the {MAX_RUNS:,} a batch takes")
            if entry.trains and p.trained_in is None:
                _check_options(entry, p, pol_sweep, pkey, fail, str(path))
            object.__setattr__(p, "sweep", pol_sweep)
    return scenario


def _check_options(
    entry: Learner,
    p: PolicySpec,
    sweep: dict[str, SweepValue],
    key: str,
    fail: Callable[[str, str], NoReturn],
    where: str,
) -> None:
    """The policy's options, and each value its sweep gives an option, checked against the learner's options
    model (the options are independent of each other, so each swept value is checked on its own)."""

    def check(options: dict, at: str) -> None:
        try:
            entry.options.check(options, p.algo)
        except OptionError as exc:
            fail(at, str(exc).rstrip("."))

    check(p.options, f"{key}.options")
    for sweep_key, values in sweep.items():
        section, _, rest = sweep_key.partition(".")
        if section != "options":
            continue
        for value in sweep_values(values):
            options = {k: (list(v) if isinstance(v, list) else v) for k, v in p.options.items()}
            set_dotted(options, rest, value, f"{where}: {key}")
            check(options, f"{key}.sweep.{sweep_key}")


def _check_trained_in(
    scenario: ScenarioFile, exp: _Experiment, p: PolicySpec, key: str, fail: Callable[[str, str], NoReturn]
) -> None:
    """A policy evaluated where it was not trained: a trained policy of the same scenario, of a level that drives
    policies trained elsewhere, of the same algo, which this policy does not configure again."""
    t = cast(TrainedIn, p.trained_in)  # the caller checks it is set
    able = [n for n, lv in registry.levels().items() if lv.drives_elsewhere]
    if not registry.level(exp.level).drives_elsewhere:
        fail(
            key,
            f"evaluates a policy trained elsewhere, which {exp.level} experiments do not; "
            f"{' and '.join(able)} experiments do",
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
    if not registry.level(source_exp.level).drives_elsewhere:
        fail(f"{key}.experiment", f"names a {source_exp.level} experiment; a {' or '.join(able)} one was expected")
    source = source_exp.policies.get(t.policy)
    if source is None:
        fail(
            f"{key}.policy",
            f"names a policy {t.policy!r} that experiments.{t.experiment} does not hold; it holds "
            f"{', '.join(source_exp.policies)}",
        )
    if not registry.level(source_exp.level).learner(source.algo).trains or source.trained_in is not None:
        fail(f"{key}.policy", f"names {t.policy!r}, which trains nothing there")
    if source.algo != p.algo:
        fail(
            f"{key.rsplit('.', 1)[0]}.algo",
            f"is {p.algo!r}, but experiments.{t.experiment}.policies.{t.policy} trains {source.algo!r}",
        )


def parse_scenario(data: Any, path: Path | str = "<scenario>") -> ScenarioFile:
    """A scenario from parsed TOML; bad content is one ScenarioError naming ``path`` and the key."""
    try:
        scenario = _scenario_model(_level_names()).model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(describe_error(path, exc)) from None
    return _semantics(scenario, path)


def apply_presets(data: Any, path: Path) -> Any:
    """Parsed TOML of the scenario file ``path`` with its presets applied: the files its ``extends`` names
    (relative to it) are read, each policy that names a ``preset`` becomes that preset's table deep-merged
    with its own keys (tables merge key by key, the policy's value wins; a preset may name a preset), and
    ``extends`` and ``preset`` are gone. Bad presets are one ScenarioError naming the file and key."""
    import copy

    policy_keys = set(PolicySpec.model_fields) | {"preset"}

    def fail(where: Path, key: str, message: str) -> NoReturn:
        raise ScenarioError(f"{where}: key {key!r} {message}.")

    def merge(base: dict, over: dict) -> dict:
        out = copy.deepcopy(base)
        for k, v in over.items():
            out[k] = merge(out[k], v) if isinstance(out.get(k), dict) and isinstance(v, dict) else copy.deepcopy(v)
        return out

    if not isinstance(data, dict):
        return data
    files = data.pop("extends", [])
    if isinstance(files, str):
        files = [files]
    if not isinstance(files, list) or not all(isinstance(f, str) and f for f in files):
        fail(path, "extends", f"needs a preset file or a list of them (paths relative to this file), not {files!r}")
    presets: dict[str, tuple[Path, dict]] = {}  # name: (its file, its table)
    for name in files:
        source = path.parent / name
        if not source.is_file():
            fail(path, "extends", f"names {name!r}, and {source} is not a file")
        try:
            held = tomllib.loads(source.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            fail(path, "extends", f"names {name!r}, and {source} is not a text file")
        except tomllib.TOMLDecodeError as exc:
            fail(path, "extends", f"names {name!r}, and {source} is not valid TOML: {str(exc).rstrip('.')}")
        for key in sorted(set(held) - {"presets"}):
            fail(source, key, "is not a key of a preset file, which holds [presets.NAME] tables only")
        if not isinstance(held.get("presets"), dict):
            fail(source, "presets", "is missing or not a table of [presets.NAME] tables")
        for pname, table in held["presets"].items():
            key = f"presets.{pname}"
            if not isinstance(table, dict):
                fail(source, key, f"needs a table of policy settings, not {table!r}")
            for k in sorted(set(table) - policy_keys):
                fail(source, f"{key}.{k}", f"is not a key of a policy; keys: {', '.join(sorted(policy_keys))}")
            if "preset" in table and not isinstance(table["preset"], str):
                fail(source, f"{key}.preset", f"needs the name of a preset, not {table['preset']!r}")
            if pname in presets:
                fail(source, key, f"is also a preset of {presets[pname][0]}")
            try:  # the preset's own values, typed as a policy's (algo aside, which a preset may leave out)
                PolicySpec.model_validate({"algo": "", **{k: v for k, v in table.items() if k != "preset"}})
            except ValidationError as exc:
                err, where = exc.errors(include_url=False)[0], [key]
                node: Any = table  # a TOML value: tables, arrays and scalars
                for part in err["loc"]:  # the part of the location that is in the file (no union tags)
                    if not (
                        isinstance(node, dict) and part in node or isinstance(node, list) and part in range(len(node))
                    ):
                        break
                    node = node[cast(Any, part)]  # a key of that table or an index of that array
                    where.append(str(part))
                fail(source, ".".join(where), f"is not a policy setting: {err['msg'][0].lower()}{err['msg'][1:]}")
            presets[pname] = (source, table)

    def resolve(name: str, chain: tuple[str, ...]) -> dict:
        source, table = presets[name]
        if name in chain:
            fail(source, f"presets.{name}.preset", f"closes a cycle of presets ({' -> '.join((*chain, name))})")
        own = {k: v for k, v in table.items() if k != "preset"}
        if "preset" not in table:
            return own
        parent = table["preset"]
        if parent not in presets:
            fail(source, f"presets.{name}.preset", f"names an unknown preset {parent!r}; known: {', '.join(presets)}")
        return merge(resolve(parent, (*chain, name)), own)

    resolved = {name: resolve(name, ()) for name in presets}  # every preset checked, used or not
    experiments = data.get("experiments")
    for ename, exp in experiments.items() if isinstance(experiments, dict) else ():
        policies = exp.get("policies") if isinstance(exp, dict) else None
        if not isinstance(policies, dict):
            continue
        for pname, policy in policies.items():
            if not isinstance(policy, dict) or "preset" not in policy:
                continue
            key, name = f"experiments.{ename}.policies.{pname}.preset", policy.pop("preset")
            if not isinstance(name, str):
                fail(path, key, f"needs the name of a preset, not {name!r}")
            if not files:
                fail(path, key, f'names a preset {name!r}, but the file extends no preset file (extends = "FILE")')
            if name not in presets:
                known = ", ".join(presets) or "none"
                fail(path, key, f"names an unknown preset {name!r}; those of {', '.join(files)} are {known}")
            policies[pname] = merge(resolved[name], policy)
    return data


def load_scenario(path: str | Path) -> ScenarioFile:
    """Read and validate a scenario file (its presets applied)."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file {path} does not exist.")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError(f"{path} is not a text file.") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path} is not valid TOML: {str(exc).rstrip('.')}.") from None
    return parse_scenario(apply_presets(data, path), path)
