"""What a level of navtactic offers the scenario schema, the batch runner and their reports: the level protocol.

A level (the grid task, the highway lanes, the corridor on a route's lanes, routing on a road network) is
one object of a :class:`Level` subclass, found through :mod:`navtactic.registry`. ``navtactic.batch``
knows levels only through this protocol: adding a level is one new :class:`Level` and its learners in the
registry, and no edit in ``navtactic/batch``.

The batch runner hands a level plain JSON-able dicts:

- the experiment's environment (``env``, the level's :attr:`Level.env_model` dumped by alias) and
  evaluation settings (``eval``, :attr:`Level.eval_model`);
- a cell's *training inputs* (:meth:`Level.train_inputs`): everything that determines a trained policy,
  whose hash is the training key under which the policy is cached; or, for a baseline that trains
  nothing, its *baseline inputs* (:meth:`Level.baseline_inputs`).

and asks it to check an environment (:meth:`Level.check_environment`), to resolve a learner's whole
configuration for the key (:meth:`Level.resolve`), to train (:meth:`Level.train`) and to evaluate
(:meth:`Level.evaluate`: one JSON row per evaluation episode). The figures its reports show are
:attr:`Level.metrics`, computed from those rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from navtactic.options import NoOptions, Options
from navtactic.seeding import MAX_SEED

Metric = tuple[str, str, Callable[[dict], float | None], bool]
"""A report's figure: (name, label, its value for one episode row (None: the row does not count), shown in %)."""
Figure = dict
"""A reference figure quoted beside ours: ``{"metric", "mean", "std" (or None), "label"}``."""


Role = Literal["learner", "baseline", "router"]


@dataclass(frozen=True)
class Learner:
    """A learner, baseline or router of one level, as the registry (:mod:`navtactic.registry`) lists it."""

    level: str
    """The level whose tasks it acts in: grid, highway (and the corridor) or navigation."""
    name: str
    role: Role
    about: str
    """One line for help texts."""
    options: type[Options] = NoOptions
    """Its options, with their defaults."""
    budget: str | None = None
    """What a scenario's ``budget`` counts (updates, epochs, generations, steps); None: it trains nothing."""
    train: Callable[..., Any] | None = None
    """Its trainer, called as its level calls trainers."""
    load: Callable[[Path, dict], Any] | None = None
    """``load(folder, sidecar) -> policy`` for a saved policy of this kind (None: it saves none)."""
    make: Callable[[], Any] | None = None
    """A baseline's policy object, made afresh (None: its level evaluates it without one, as the A* oracle)."""

    @property
    def trains(self) -> bool:
        return self.role == "learner"

    @property
    def saves_policy(self) -> bool:
        """Whether training leaves a policy folder (the Q-learning router trains inside each query instead)."""
        return self.load is not None


def policy_level(sidecar: dict) -> str | None:
    """The level a sidecar's policy was trained for (grid sidecars before levels had only a grid spec)."""
    return sidecar.get("level") or ("grid" if "grid_spec" in sidecar else None)


Seed = Annotated[int, Field(ge=0, le=MAX_SEED)]
"""A seed in a scenario file: a whole number from 0 to :data:`~navtactic.seeding.MAX_SEED`."""


class Settings(BaseModel):
    """A level's environment or evaluation settings in a scenario file: unknown keys refused, frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class Share:
    """A metric's value that is 1 or 0 for each episode row (None: the row does not count): its figure is a share
    of episodes, whose interval in a report is Clopper-Pearson's exact binomial one
    (:func:`navtactic.stats.binomial_ci95`) over the episodes, not a bootstrap."""

    def __init__(self, value: Callable[[dict], bool | None]) -> None:
        self.value = value

    def __call__(self, row: dict) -> float | None:
        v = self.value(row)
        return None if v is None else float(bool(v))


def flag(key: str) -> Share:
    """A metric's value: whether the row's ``key`` holds (None where the row has none)."""
    return Share(lambda r: r.get(key))


def number(key: str, only: str | None = None) -> Callable[[dict], float | None]:
    """A metric's value: the row's number ``key`` (only in rows where ``only`` holds, when given)."""

    def value(r: dict) -> float | None:
        if only is not None and not r.get(only):
            return None
        v = r.get(key)
        return None if v is None else float(v)

    return value


class Level:
    """A level of the batch runner (see the module's docstring); subclasses set the attributes and methods.

    A level holds its learners (:meth:`add`, :meth:`learner`); two levels may share one table (the
    corridor drives the highway's learners)."""

    name: ClassVar[str]
    """The name scenario files give as an experiment's ``level``."""
    policy_level: ClassVar[str]
    """The level its learners belong to (their :attr:`Learner.level`, a saved policy's sidecar ``level``)."""
    about: ClassVar[str] = ""
    env_model: ClassVar[type[Settings]]
    eval_model: ClassVar[type[Settings]]
    metrics: ClassVar[list[Metric]]
    anchors: ClassVar[dict[str, Callable[[dict], Figure | None]]] = {}
    """Reference figures a policy of this level may name as its ``anchor``: name -> figure of a cell (as a dict)."""
    drives_elsewhere: ClassVar[bool] = False
    """Whether a policy trained in another experiment of the scenario may be evaluated here (``trained_in``)."""
    torch: ClassVar[Literal["never", "training", "always"]] = "never"
    """When a cell of this level uses torch (then on one thread: one cell per core)."""

    def __init__(self, learners: dict[str, Learner] | None = None) -> None:
        self.table: dict[str, Learner] = {} if learners is None else learners

    def add(self, learner: Learner) -> Learner:
        """Add a learner of this level; a name the level already has is refused."""
        from navtactic.errors import NavtacticError

        if learner.level != self.policy_level:
            raise NavtacticError(f"{learner.name} is a {learner.level} learner, not one of the {self.name} level.")
        if self.table.get(learner.name, learner) is not learner:
            raise NavtacticError(f"the {self.name} level already has a learner {learner.name!r}.")
        self.table[learner.name] = learner
        return learner

    def learner(self, name: str) -> Learner:
        """The learner ``name``; an unknown one is one sentence naming the level's learners."""
        from navtactic.errors import NavtacticError

        found = self.table.get(name)
        if found is None:
            raise NavtacticError(f"unknown {self.name} algorithm {name!r}; choose one of {', '.join(self.table)}.")
        return found

    def trainer(self, name: str) -> Learner:
        """The learner ``name`` that trains; an unknown one, or a baseline, is one sentence naming those that do."""
        from navtactic.errors import NavtacticError

        found = self.table.get(name)
        if found is None or not found.trains:
            trainable = ", ".join(e.name for e in self.entries("learner"))
            what = f"unknown {self.name} algorithm {name!r}" if found is None else f"{name} trains nothing"
            raise NavtacticError(f"{what}; choose one of {trainable}.")
        return found

    def load(self, directory: str | Path) -> tuple[Any, dict]:
        """The policy saved in ``directory`` and its sidecar, loaded by its learner's loader; a folder that holds
        no policy of this level, or of a kind it does not know, is one :class:`~navtactic.errors.PolicyFileError`."""
        from navtactic.artifacts import read_sidecar
        from navtactic.errors import PolicyFileError

        directory = Path(directory)
        sidecar = read_sidecar(directory)
        found, kind = policy_level(sidecar), sidecar["kind"]
        if found is None:
            raise PolicyFileError(
                f"{directory} is not a {self.policy_level} policy: its sidecar names neither a grid spec nor a level."
            )
        if found != self.policy_level:
            raise PolicyFileError(f"{directory} holds a {found} policy, not a {self.policy_level} policy.")
        entry = self.table.get(kind)
        if entry is None or entry.load is None:
            kinds = [e.name for e in self.entries() if e.saves_policy]
            raise PolicyFileError(
                f"{directory} holds a {found} policy of kind {kind!r}, which is not one of {', '.join(kinds)}."
            )
        return entry.load(directory, sidecar), sidecar

    def entries(self, *roles: Role) -> list[Learner]:
        """The level's learners of ``roles`` (all, when none are named), in the order they were added."""
        return [e for e in self.table.values() if not roles or e.role in roles]

    def train_inputs(self, env: dict, learner: Learner, budget: int | None, options: dict, seed: int) -> dict:
        """A trained cell's training inputs: the environment's part that shapes training, the algo, its options
        (the budget put where the learner reads it) and the seed."""
        raise NotImplementedError

    def baseline_inputs(self, env: dict, algo: str) -> dict:
        """What defines a baseline's cell: the algo and the environment it is evaluated in."""
        raise NotImplementedError

    def evaluation_environment(self, env: dict) -> dict:
        """Where a policy trained elsewhere is driven in this experiment (``drives_elsewhere`` levels)."""
        raise NotImplementedError

    def environments(self, task: dict) -> list[dict]:
        """The environments of training or baseline inputs ``task`` that :meth:`check_environment` checks
        (each once per batch)."""
        return [task]

    def check_environment(self, environment: dict) -> None:
        """Refuse an environment that cannot be built (a network, edge or route that does not exist; a
        split larger than the task) with one sentence, before anything runs."""

    def resolve(self, learner: Learner, train: dict) -> dict:
        """The learner's whole configuration for training inputs ``train``, checked: its defaults under the
        options and whatever else it reads (a config file's text, the environment's config). JSON-able; it
        goes into the training key, so a changed default retrains as a changed option does."""
        raise NotImplementedError

    def train(self, learner: Learner, train: dict, out: Path, resume: bool = False) -> None:
        """Train the policy of ``train`` into the empty folder ``out`` on one core (``resume``: go on from the
        learner's checkpoint in ``out``; none there is a :class:`~navtactic.errors.CheckpointError`)."""
        raise NotImplementedError

    def evaluate(
        self,
        learner: Learner,
        seed: int | None,
        train: dict | None,
        evaluation: dict,
        policy: Any,
        sidecar: dict | None,
    ) -> list[dict]:
        """One JSON row per evaluation episode of the cell's policy: ``policy`` the trained one loaded from
        its folder (with its ``sidecar``), or None for a baseline or a learner that keeps no folder."""
        raise NotImplementedError

    def help_text(self, *roles: Role) -> str:
        """``name (about); ...`` of the level's learners of ``roles``, for a command's ``--help``."""
        return "; ".join(f"{e.name} ({e.about})" for e in self.entries(*roles))
