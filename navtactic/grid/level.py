"""The grid task as a level of the batch runner, and its learners in the registry.

An experiment's ``env`` is the grid task (:class:`GridEnv`: grid size, walls and items per grid, reward,
the train/test split) and its ``eval`` which grids the policies are evaluated on (:class:`EvalGrid`). A
trained cell's training inputs are the task's spec and split, the algo, its options (its ``budget`` as
the option its learner counts in: ``updates``, ``epochs`` or ``generations``) and the seed; an evaluation
row is one grid: solved, steps, A*'s steps.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field

from navtactic.artifacts import read_text
from navtactic.errors import CheckpointError, NavtacticError
from navtactic.grid.anchors import ANCHORS
from navtactic.grid.options import DqnOptions, DqnThesisOptions, FastNeatOptions, GridNeatOptions, HyperNeatOptions
from navtactic.level import Learner, Level, Seed, Settings, Share, flag, number

if TYPE_CHECKING:
    from navtactic.grid.job import GridTrainJob
    from navtactic.grid.world import GridSpec
    from navtactic.learn.policy import Policy

SPEC_KEYS = ("grid_size", "walls", "minus", "plus", "reward")
SPLIT_KEYS = ("train_grids", "test_grids", "split_seed")


class GridEnv(Settings):
    grid_size: Annotated[int, Field(ge=3, le=12)] = 6
    walls: Annotated[int, Field(ge=0)] = 1
    minus: Annotated[int, Field(ge=0)] = 1
    plus: Annotated[int, Field(ge=1)] = 1
    reward: Literal["thesis", "steps"] = "thesis"
    train_grids: Annotated[int, Field(gt=0)] = 7500
    test_grids: Annotated[int, Field(ge=0)] = 2500
    split_seed: Seed = 0


class EvalGrid(Settings):
    split: Literal["test", "train", "all"] = "test"
    episodes: Annotated[int, Field(gt=0)] | None = None
    """Grids to evaluate on, drawn from the split with ``seed`` (none: every grid of the split)."""
    seed: Seed = 0


def grid_spec(spec: dict) -> GridSpec:
    """The :class:`~navtactic.grid.world.GridSpec` of a task's spec dict (``grid_size``, ``walls``, ...)."""
    from navtactic.grid.world import GridSpec

    return GridSpec(
        height=spec["grid_size"],
        width=spec["grid_size"],
        walls=spec["walls"],
        minus=spec["minus"],
        plus=spec["plus"],
        reward=spec["reward"],
    )


def _grid_count(spec: dict) -> int:
    from navtactic.grid.world import shared_world

    return len(shared_world(grid_spec(spec)))


# -- the learners: trainers (job, world, train grids, test grids) -> (policy, info) and loaders -------------
def _train_dqn(job, world, train, test):
    from navtactic.grid.dqn import train_dqn

    return train_dqn(job, world, train, test)


def _train_dqn_thesis(job, world, train, test):
    from navtactic.grid.dqn import train_thesis

    return train_thesis(job, world, train, test)


def _neat_trainer(options: type[GridNeatOptions]):
    def train(job, world, train, test):
        from navtactic.grid.neat import train_neat

        return train_neat(job, world, train, test, options)

    return train


def _load_dqn(directory: Path, sidecar: dict):
    from navtactic.grid.dqn import load

    return load(directory, sidecar)


def _load_neat(directory: Path, sidecar: dict):
    from navtactic.grid.neat import load

    return load(directory, sidecar)


def _neat(name: str, about: str, options: type[GridNeatOptions]) -> Learner:
    return Learner("grid", name, "learner", about, options, "generations", _neat_trainer(options), _load_neat)


LEARNERS = (
    Learner("grid", "astar", "baseline", "the A* oracle: every grid in A*'s steps"),
    Learner("grid", "dqn", "learner", "our best DQN", DqnOptions, "updates", _train_dqn, _load_dqn),
    Learner(
        "grid",
        "dqn-thesis",
        "learner",
        "Algorithm 1 as written",
        DqnThesisOptions,
        "epochs",
        _train_dqn_thesis,
        _load_dqn,
    ),
    _neat("neat", "our best NEAT setup", FastNeatOptions),
    _neat("neat-thesis", "the thesis's NEAT config", GridNeatOptions),
    _neat("hyperneat", "a CPPN painting the weights on the grid's geometry", HyperNeatOptions),
)


class GridLevel(Level):
    name = "grid"
    policy_level = "grid"
    about = "the thesis's grid task: 6x6 grids, a wall, a minus and a plus item, four moves"
    env_model = GridEnv
    eval_model = EvalGrid
    metrics = [
        ("result_value", "result value", flag("solved"), True),
        (
            "optimal_rate",
            "optimal steps (of solved)",
            Share(lambda r: r["extra_steps"] == 0 if r["solved"] else None),
            True,
        ),
        ("extra_steps", "extra steps per solved grid", number("extra_steps", only="solved"), False),
    ]
    anchors = ANCHORS
    torch = "training"

    def train_inputs(self, env: dict, learner: Learner, budget: int | None, options: dict, seed: int) -> dict:
        if budget is not None:
            options[learner.budget] = budget
        return {
            "level": "grid",
            "spec": {k: env[k] for k in SPEC_KEYS},
            "split": {k: env[k] for k in SPLIT_KEYS},
            "algo": learner.name,
            "options": options,
            "seed": seed,
        }

    def baseline_inputs(self, env: dict, algo: str) -> dict:
        return {
            "level": "grid",
            "algo": algo,
            "spec": {k: env[k] for k in SPEC_KEYS},
            "split": {k: env[k] for k in SPLIT_KEYS},
        }

    def environments(self, task: dict) -> list[dict]:
        return [{"spec": task["spec"], "split": task["split"]}]

    def check_environment(self, environment: dict) -> None:
        spec, split = environment["spec"], environment["split"]
        total = _grid_count(spec)
        if split["train_grids"] + split["test_grids"] > total:
            raise NavtacticError(
                f"a split of {split['train_grids']:,} + {split['test_grids']:,} grids is larger "
                f"than the {total:,} grids of this task"
            )

    def resolve(self, learner: Learner, train: dict) -> dict:
        options = learner.options.resolve(train["options"], learner.name)
        if not issubclass(learner.options, GridNeatOptions):
            return {"options": options}
        from navtactic.grid.neat import grid_config_path

        path = options["neat_config"] or grid_config_path(learner.options.shipped_config)
        return {"options": options, "neat_config": read_text(path, "NEAT config")}

    def train(self, learner: Learner, train: dict, out: Path, resume: bool = False) -> None:
        from navtactic.grid.job import GridTrainJob, train_with

        if resume and not (out / "checkpoint.json").is_file():
            raise CheckpointError(f"{out} holds no checkpoint of {learner.name}.")
        job = GridTrainJob(
            algo=learner.name,
            seed=train["seed"],
            out=out,
            spec=grid_spec(train["spec"]),
            options=dict(train["options"]),
            progress=False,
            resume=resume,
            **train["split"],
        )
        assert learner.train is not None  # a learner that trains has a trainer
        train_with(job, learner.train)

    def evaluate(
        self,
        learner: Learner,
        seed: int | None,
        train: dict | None,
        evaluation: dict,
        policy: Any,
        sidecar: dict | None,
    ) -> list[dict]:
        import numpy as np

        from navtactic.grid.job import grid_sets
        from navtactic.grid.metrics import rollout
        from navtactic.grid.world import shared_world

        source = train or evaluation["baseline"]
        world = shared_world(grid_spec(source["spec"]))
        grids = grid_sets(world, source["split"], evaluation["split"])
        if evaluation["episodes"] is not None and evaluation["episodes"] < len(grids):
            rng = np.random.default_rng(evaluation["seed"])
            grids = np.sort(rng.choice(grids, size=evaluation["episodes"], replace=False))
        optimal = world.optimal_steps()[grids]
        if policy is None:  # the A* oracle: every grid solved in A*'s steps
            solved, steps = np.ones(len(grids), dtype=bool), optimal.copy()
        else:
            solved, steps = rollout(world, grids, policy.act)
        return [
            {
                "episode": i,
                "grid": int(g),
                "solved": bool(ok),
                "steps": int(n),
                "optimal_steps": int(o),
                "extra_steps": int(n - o) if ok else None,
            }
            for i, (g, ok, n, o) in enumerate(zip(grids, solved, steps, optimal, strict=True))
        ]


GRID = GridLevel()
for _entry in LEARNERS:
    GRID.add(_entry)
LEVELS = (GRID,)


def evaluate_policy_dir(directory: str | Path, split: str) -> tuple:
    """The grid policy saved in ``directory``, loaded, and its Table 4.13 figures on the named grid set of the task
    and split it was trained on: (metrics, sidecar)."""
    from navtactic.grid.job import evaluate_saved

    policy, sidecar = GRID.load(directory)
    return evaluate_saved(policy, sidecar, split), sidecar


def fit_grid_policy(job: GridTrainJob) -> tuple[Policy, dict]:
    """Train the grid learner ``job.algo`` (a :class:`~navtactic.grid.job.GridTrainJob`), save it into
    ``job.out`` with sidecar, curve and plot (:func:`~navtactic.grid.job.train_with`); return the policy and
    the summary."""
    from navtactic.grid.job import train_with

    trainer = GRID.trainer(job.algo).train
    assert trainer is not None  # GRID.trainer gives learners that train
    return train_with(job, trainer)


def train_grid_policy(job: GridTrainJob) -> dict:
    """:func:`fit_grid_policy`'s summary."""
    return fit_grid_policy(job)[1]
