"""The highway scenarios and the corridor as levels of the batch runner, and the highway learners in the registry.

A ``highway`` experiment's ``env`` names one of highway-env's scenarios (:class:`HighwayEnv`), a
``corridor`` experiment's a route on a SUMO network whose lanes the corridor lays end to end
(:class:`CorridorEnv`); both add highway-env config (``settings``) and choose the simulator learners train
and are evaluated on. Both levels drive the same learners (the corridor shares the highway's table); a
policy trained in one experiment may be driven in another (``trained_in``), in that experiment's road,
traffic and simulator with its own action, observation and decision rate. A cell's training inputs are
``{"level": "highway", "scenario", "overrides", "simulator", "algo", "options", "steps", "seed"}``; an
evaluation row is one episode (:class:`~navtactic.highway.episode.Episode`).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal

from pydantic import ConfigDict, Field

from navtactic.artifacts import read_text
from navtactic.errors import NavtacticError
from navtactic.highway.options import ALGOS, DqnBatchedOptions, HighwayNeatOptions, PpoBatchedOptions
from navtactic.level import Learner, Level, Seed, Settings, flag, number

if TYPE_CHECKING:
    from navtactic.highway.job import HighwayTrainJob


class HighwayEnv(Settings):
    scenario: Literal["highway-fast", "highway", "exit", "merge"] = "highway-fast"
    settings: dict[str, Any] = Field(default_factory=dict)
    """highway-env config keys on top of the scenario's (those of --env-set)."""
    simulator: Literal["stock", "batched"] = "stock"
    """Where learners train and are evaluated: ``stock`` highway-env or ``batched``, its batched simulator (the
    baselines read highway-env's road and always drive stock highway-env)."""


class CorridorEnv(Settings):
    net: str = "A10KW"
    from_: str = Field("290296351", alias="from")
    to: str = "264308373"
    settings: dict[str, Any] = Field(default_factory=dict)
    simulator: Literal["stock", "batched"] = "stock"

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class EvalHighway(Settings):
    episodes: Annotated[int, Field(gt=0)] = 10
    seed: Seed = 0
    """Which block of evaluation seeds (the same block for every policy)."""


# -- the learners: trainers HighwayTrainJob -> (policy, summary) and loaders -----------------------------
def _train_sb3(job):
    from navtactic.highway.train import train

    return train(job)


def _train_neat(job):
    from navtactic.highway.neat import train_neat

    return train_neat(job)


def _train_ppo_batched(job):
    from navtactic.highway.ppo import train

    return train(job)


def _train_dqn_batched(job):
    from navtactic.highway.dqn import train

    return train(job)


def _load_dqn_batched(directory: Path, sidecar: dict):
    from navtactic.highway.dqn import load

    return load(directory, sidecar)


def _load_ppo_batched(directory: Path, sidecar: dict):
    from navtactic.highway.ppo import load

    return load(directory, sidecar)


def _load_sb3(directory: Path, sidecar: dict):
    from navtactic.highway.train import load

    return load(directory, sidecar)


def _load_neat(directory: Path, sidecar: dict):
    from navtactic.highway.neat import load

    return load(directory, sidecar)


def _idm():
    from navtactic.highway.drivers import IDMDriver

    return IDMDriver()


def _lane():
    from navtactic.highway.drivers import LaneDriver

    return LaneDriver()


def _sb3(name: str, about: str, options) -> Learner:
    return Learner("highway", name, "learner", about, options, "steps", _train_sb3, _load_sb3)


LEARNERS = (
    Learner(
        "highway", "idm", "baseline", "IDM+MOBIL, highway-env's own traffic model, through the ego's actions", make=_idm
    ),
    Learner("highway", "lane", "baseline", "keeps its lane at its starting speed", make=_lane),
    *(_sb3(name, algo.about, algo.options) for name, algo in ALGOS.items()),  # the SB3 learners, listed once
    Learner(
        "highway",
        "ppo-batched",
        "learner",
        "PPO on hundreds of roads of the batched simulator at once, large batches, normalised observations",
        PpoBatchedOptions,
        "steps",
        _train_ppo_batched,
        _load_ppo_batched,
    ),
    Learner(
        "highway",
        "dqn-batched",
        "learner",
        "the thesis's MLP-DQN on hundreds of roads of the batched simulator at once, a replay buffer of arrays",
        DqnBatchedOptions,
        "steps",
        _train_dqn_batched,
        _load_dqn_batched,
    ),
    Learner(
        "highway",
        "neat",
        "learner",
        "the shared NEAT core with tanh outputs",
        HighwayNeatOptions,
        "generations",
        _train_neat,
        _load_neat,
    ),
)


def highway_job(train: dict, out: Path | None, resume: bool = False) -> HighwayTrainJob:
    """The highway trainer's job for training inputs ``train`` (a preflight check passes ``out`` None). The option
    ``minutes`` is the trainer's wall-time budget (as ``--minutes``), not a learner option."""
    from navtactic.highway.job import HighwayTrainJob

    options = dict(train["options"])
    minutes = options.pop("minutes", None)
    return HighwayTrainJob(
        algo=train["algo"],
        env=train["scenario"],
        seed=train["seed"],
        out=out,
        steps=train["steps"],
        minutes=minutes,
        options=options,
        overrides=dict(train["overrides"]),
        simulator=train["simulator"],
        progress=False,
        resume=resume,
    )


class HighwayLevel(Level):
    name = "highway"
    policy_level = "highway"
    about = "highway-env's highway, exit and merge scenarios with continuous actions and traffic behind"
    env_model: ClassVar[type[Settings]] = HighwayEnv
    eval_model = EvalHighway
    metrics = [
        ("collision_rate", "collision rate", flag("collision"), True),
        ("offroad_rate", "off-road rate", flag("offroad"), True),
        ("mean_speed", "mean speed [m/s]", number("mean_speed"), False),
        ("mean_return", "mean return", number("episode_return"), False),
        ("mean_progress_m", "progress [m]", number("progress_m"), False),
        ("lane_changes", "lane changes", number("lane_changes"), False),
        ("lane_change_share", "changing lanes", number("lane_change_share"), True),
        ("overtakes", "overtakes", number("overtakes"), False),
        ("mean_headway_s", "time headway [s]", number("mean_headway_s"), False),
    ]
    drives_elsewhere = True
    torch = "always"

    def task(self, env: dict) -> dict:
        """The highway scenario, its config overrides and the simulator of an experiment's ``env``."""
        return {
            "scenario": env["scenario"],
            "overrides": copy.deepcopy(env.get("settings", {})),
            "simulator": env["simulator"],
        }

    def train_inputs(self, env: dict, learner: Learner, budget: int | None, options: dict, seed: int) -> dict:
        return {
            "level": "highway",
            **self.task(env),
            "algo": learner.name,
            "options": options,
            "steps": budget,
            "seed": seed,
        }

    def baseline_inputs(self, env: dict, algo: str) -> dict:
        # a driver that reads highway-env's road drives stock highway-env whatever learners use; IDM+MOBIL
        # drives the experiment's simulator (Driver.batched)
        make = self.learner(algo).make
        batched = make is not None and getattr(make(), "batched", False)
        task = self.task(env)
        return {"level": "highway", "algo": algo, **task, "simulator": task["simulator"] if batched else "stock"}

    def evaluation_environment(self, env: dict) -> dict:
        return self.task(env)

    def environments(self, task: dict) -> list[dict]:
        return [{"scenario": task["scenario"], "overrides": task["overrides"]}]

    def check_environment(self, environment: dict) -> None:
        from navtactic.highway.scenarios import resolved_config

        resolved_config(environment["scenario"], environment["overrides"])

    def resolve(self, learner: Learner, train: dict) -> dict:
        from navtactic.highway.job import check_budget
        from navtactic.highway.scenarios import resolved_config
        from navtactic.highway.train import resolve_algo

        job = highway_job(train, None)
        check_budget(job, ("budget", "options.minutes"))
        if issubclass(learner.options, HighwayNeatOptions):
            from navtactic.highway.neat import resolve_options
            from navtactic.learn.neat.config import shipped_config_path

            opts = HighwayNeatOptions.keyed(resolve_options(job))
            path = opts["neat_config"] or shipped_config_path("navtactic.highway", learner.options.shipped_config)
            return {
                "options": opts,
                "neat_config": read_text(path, "NEAT config"),
                "env": resolved_config(train["scenario"], train["overrides"]),
            }
        if issubclass(learner.options, DqnBatchedOptions):
            from navtactic.highway import dqn

            opts, overrides = dqn.resolve(job)
            fields: dict[str, Any] = {"options": DqnBatchedOptions.keyed(opts)}
            steps = dqn.STEPS
        elif issubclass(learner.options, PpoBatchedOptions):
            from navtactic.highway import ppo

            overrides = train["overrides"]
            fields, steps = {"options": PpoBatchedOptions.keyed(ppo.resolve_options(job))}, ppo.STEPS
        else:
            algo, hyper, overrides = resolve_algo(job)
            fields, steps = {"sb3": algo.sb3, "hyper": algo.options.keyed(hyper)}, algo.steps
        resolved = {**fields, "steps": train["steps"] or steps, "env": resolved_config(train["scenario"], overrides)}
        if job.minutes is not None:  # only then: step-budgeted policies keep their keys
            resolved["minutes"] = job.minutes
        return resolved

    def train(self, learner: Learner, train: dict, out: Path, resume: bool = False) -> None:
        assert learner.train is not None  # a learner that trains has a trainer
        learner.train(highway_job(train, out, resume))

    def evaluate(
        self,
        learner: Learner,
        seed: int | None,
        train: dict | None,
        evaluation: dict,
        policy: Any,
        sidecar: dict | None,
    ) -> list[dict]:
        from navtactic.highway.evaluation import evaluate, interface, policy_task

        if policy is None:
            assert learner.make is not None  # a highway baseline is a driver made afresh
            base = evaluation["baseline"]
            policy, env, overrides, simulator = learner.make(), base["scenario"], base["overrides"], base["simulator"]
        elif "env" in evaluation:  # trained in another experiment: this one's road, traffic and simulator, the
            # policy's own action, observation and decision frequency
            assert sidecar is not None  # a trained policy comes with its sidecar
            _, trained = policy_task(sidecar, None)
            there = evaluation["env"]
            env, simulator = there["scenario"], there["simulator"]
            overrides = {**there["overrides"], **interface(trained)}
        else:
            assert sidecar is not None and train is not None  # a policy trained in this experiment
            env, overrides = policy_task(sidecar, None)
            simulator = train["simulator"]
        rows, _ = evaluate(
            env,
            policy,
            episodes=evaluation["episodes"],
            seed=evaluation["seed"],
            overrides=overrides,
            simulator=simulator,
        )
        return [{"episode": i, **r.to_dict()} for i, r in enumerate(rows)]


class CorridorLevel(HighwayLevel):
    name = "corridor"
    about = "the lanes of a route on a SUMO network laid end to end, with highway-env's traffic"
    env_model = CorridorEnv
    metrics = [*HighwayLevel.metrics, ("route_completion_rate", "route completion", flag("route_completed"), True)]

    def task(self, env: dict) -> dict:
        overrides = copy.deepcopy(env.get("settings", {}))
        overrides["route"] = {"net": env["net"], "from": env["from"], "to": env["to"]}
        return {"scenario": "corridor", "overrides": overrides, "simulator": env["simulator"]}

    def check_environment(self, environment: dict) -> None:
        route = environment["overrides"].get("route") or {}
        try:
            super().check_environment(environment)
        except NavtacticError as exc:
            where = ", ".join(f"{k} {route[k]}" for k in ("net", "from", "to") if k in route)
            raise NavtacticError(f"({where}): {str(exc).rstrip('.')}.") from None


HIGHWAY = HighwayLevel()
for _entry in LEARNERS:
    HIGHWAY.add(_entry)
CORRIDOR = CorridorLevel(HIGHWAY.table)
LEVELS = (HIGHWAY, CORRIDOR)
