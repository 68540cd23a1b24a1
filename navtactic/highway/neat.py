"""NEAT on the highway scenarios: the shared NEAT core with the highway's fitness and output decoding.

The network reads the Kinematics observation flattened (63 inputs) and its two tanh outputs are the
continuous action (acceleration, steering in [-1, 1]). A generation's fitness is each genome's mean
tactical return over ``episodes`` training episodes whose seeds come from the run's seed and the
generation (the same episodes for every genome of the generation, new ones each generation, all
below the evaluation seeds); the episodes run in ``workers`` processes. The generation's best is
judged on ``validation_episodes`` fixed episodes, and the run keeps the genome that did best there.

``progress_weight`` (default 1) scales the progress term of the tactical return in the fitness (the
collision and off-road penalties stay): above 1 it trades more collision risk for speed.

With ``--sim batched`` (the job's ``simulator``) the episodes of a whole generation run
at once on the batched simulator (:mod:`navtactic.highway.sim`, highway-env's dynamics within
1e-6 m) in this process; the episodes, seeds and fitness are the same as on highway-env.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path
from typing import Any, cast

import numpy as np

from navtactic.artifacts import write_sidecar
from navtactic.errors import NavtacticError, PolicyFileError
from navtactic.highway.episode import Episode
from navtactic.highway.evaluation import EVAL_SEED_BASE, run_episode
from navtactic.highway.job import HighwayTrainJob, check_budget, check_out_dir
from navtactic.highway.options import HighwayNeatOptions
from navtactic.highway.reward import COLLISION, OFFROAD
from navtactic.highway.scenarios import make_env, scenario
from navtactic.highway.sim.spec import check_simulator
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import shipped_config_path
from navtactic.learn.neat.core import Evolution, evolve
from navtactic.learn.neat.evaluator import CompiledNet, net_from_dict
from navtactic.seeding import check_seed

GENOME = "genome.json"
ENCODING = "kinematics"
NUM_OUTPUTS = 2


class NetDriver:
    """A compiled network as a policy: flattened observations in, tanh outputs as the action."""

    def __init__(self, net: CompiledNet) -> None:
        self.net = net

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        single = obs.ndim == 2
        x = obs.reshape(1 if single else obs.shape[0], -1)
        out = np.clip(self.net.activate(x), -1.0, 1.0).astype(np.float32)
        return out[0] if single else out


class HighwayNeatPolicy(NetDriver):
    """A NEAT genome (JSON) driving on the highway."""

    kind = "neat"

    def __init__(self, genome: dict, observation_shape: tuple[int, ...]) -> None:
        super().__init__(net_from_dict(genome, NUM_OUTPUTS))
        self.genome = genome
        self.description = {
            "observation_space": {"type": "Box", "shape": list(observation_shape)},
            "action_space": {"type": "Box", "shape": [NUM_OUTPUTS]},
        }

    def save(self, directory: Path) -> None:
        genome_io.save_genome_file(Path(directory) / GENOME, self.genome, self.net.num_inputs, ENCODING, NUM_OUTPUTS)


def load(directory: Path, sidecar: dict) -> HighwayNeatPolicy:
    """Loader registered for highway NEAT: the JSON genome of a policy folder."""
    data = genome_io.load_genome_file(Path(directory) / GENOME, NUM_OUTPUTS, (ENCODING,))
    shape = tuple(sidecar.get("observation_shape") or ())
    if int(np.prod(shape)) != data["num_inputs"]:
        raise PolicyFileError(
            f"NEAT genome {Path(directory) / GENOME} has {data['num_inputs']} inputs, but its "
            f"sidecar's observations have shape {shape}."
        )
    try:
        return HighwayNeatPolicy(data, shape)
    except ValueError as exc:
        raise PolicyFileError(f"NEAT genome {Path(directory) / GENOME} cannot be compiled: {exc}.") from None


# -- fitness in worker processes -------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(env_name: str, overrides: dict) -> None:
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    _WORKER["env"] = make_env(env_name, overrides)


def _episodes(task: tuple[CompiledNet, list[int]]) -> list[Episode]:
    net, seeds = task
    driver = NetDriver(net)
    return [run_episode(_WORKER["env"], driver, s) for s in seeds]


class HighwayNeatTask:
    """The highway's fitness for the NEAT core."""

    num_outputs = NUM_OUTPUTS

    def __init__(
        self,
        env_name: str,
        overrides: dict,
        seed: int,
        episodes: int,
        validation: int,
        workers: int,
        simulator: str = "stock",
        progress_weight: float = 1.0,
    ) -> None:
        self.env_name, self.overrides, self.seed = env_name, overrides, seed
        self.progress_weight = float(progress_weight)
        self.episodes, self.validation = episodes, validation
        self.simulator = simulator
        self.sims: dict[int, Any] = {}
        probe = make_env(env_name, overrides)
        self.observation_shape = tuple(cast(tuple[int, ...], probe.observation_space.shape))  # a Box
        if not (hasattr(probe.action_space, "shape") and probe.action_space.shape == (NUM_OUTPUTS,)):
            raise NavtacticError(
                f"neat drives with continuous (acceleration, steering) actions; this scenario's "
                f"action space is {probe.action_space}."
            )
        probe.close()
        self.num_inputs = int(np.prod(self.observation_shape))
        self.steps = 0
        if simulator == "batched":
            from navtactic.highway.sim.simulator import BatchedHighway

            BatchedHighway(env_name, 1, overrides)  # refuses a scenario it does not model, before any work
            self.pool = None
        elif workers > 1:
            self.pool = mp.get_context("fork").Pool(workers, _init_worker, (env_name, overrides))
        else:
            self.pool = None
            _init_worker(env_name, overrides)

    def seeds(self, generation: int | str, n: int) -> list[int]:
        tag = 0x7E57 if generation == "validation" else int(generation)
        rng = np.random.default_rng([self.seed, tag, 0x4E45])
        return [int(s) for s in rng.integers(EVAL_SEED_BASE, size=n)]

    def run(self, nets: list[CompiledNet], seeds: list[int]) -> list[list[Episode]]:
        tasks = [(net, seeds) for net in nets]
        if self.simulator == "batched":
            out = self._run_batched(nets, seeds)
        elif self.pool is None:
            out = [_episodes(t) for t in tasks]
        else:
            out = self.pool.map(_episodes, tasks, chunksize=max(1, len(tasks) // 8))
        self.steps += sum(e.steps for rows in out for e in rows)
        return out

    def _run_batched(self, nets: list[CompiledNet], seeds: list[int]) -> list[list[Episode]]:
        """Every net's episodes at once: episode ``i`` is net ``i // len(seeds)`` on seed ``i % len(seeds)``."""
        from navtactic.highway.sim.simulator import BatchedHighway
        from navtactic.highway.sim.vector import run_episodes

        width = len(nets) * len(seeds)
        if width not in self.sims:
            self.sims[width] = BatchedHighway(self.env_name, width, self.overrides)
        drivers = [NetDriver(net) for net in nets]

        def act(obs: np.ndarray, which: np.ndarray) -> np.ndarray:
            owner = which // len(seeds)
            actions = np.empty((len(which), NUM_OUTPUTS), dtype=np.float32)
            for n in np.unique(owner):
                rows = owner == n
                actions[rows] = drivers[n].act(obs[rows])
            return actions

        rows = run_episodes(self.env_name, act, [s for _ in nets for s in seeds], sim=self.sims[width])
        return [rows[i * len(seeds) : (i + 1) * len(seeds)] for i in range(len(nets))]

    def score(self, episodes: list[Episode]) -> float:
        """A genome's fitness on its episodes: the mean tactical return, its progress term times
        ``progress_weight``."""
        w = self.progress_weight
        penalties = [COLLISION * e.collision + OFFROAD * (e.offroad and not e.collision) for e in episodes]
        return float(np.mean([p + w * (e.episode_return - p) for e, p in zip(episodes, penalties, strict=True)]))

    def fitness(self, nets: list[CompiledNet], generation: int) -> list[float]:
        return [self.score(r) for r in self.run(nets, self.seeds(generation, self.episodes))]

    def judge(self, net: CompiledNet, generation: int, fitness: float) -> tuple[float, dict]:
        (rows,) = self.run([net], self.seeds("validation", self.validation))
        score = self.score(rows)
        return score, {
            "generation": generation + 1,
            "generation_fitness": float(fitness),
            "validation_score": score,
            "validation_return": float(np.mean([e.episode_return for e in rows])),
            "validation_collision_rate": float(np.mean([e.collision for e in rows])),
            "validation_speed": float(np.mean([e.mean_speed for e in rows])),
            "env_steps": self.steps,
        }

    def close(self) -> None:
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()


def resolve_options(job: HighwayTrainJob) -> dict:
    """Every option of the job's run, checked (:class:`~navtactic.highway.options.HighwayNeatOptions`):
    ``job.steps`` is its generations, ``job.minutes`` and ``job.workers`` its clock and processes."""
    options = dict(job.options)
    if job.steps is not None:
        options["generations"] = job.steps
    options["minutes"], options["workers"] = job.minutes, job.workers
    return HighwayNeatOptions.resolve(options, "neat")


def train_neat(job: HighwayTrainJob) -> tuple[HighwayNeatPolicy, dict]:
    """Evolve a highway NEAT policy (``job.steps``: generations) and save it with its sidecar into
    ``job.out``; return it and the summary."""
    check_seed(job.seed, "seed")
    check_budget(job)
    s = scenario(job.env)
    out = Path(job.folder())
    check_simulator(job.simulator)
    check_out_dir(out, job.resume)  # resumed: the NEAT core looks for its checkpoint
    opts = resolve_options(job)
    tasks: list[HighwayNeatTask] = []

    def make_task(o: dict) -> HighwayNeatTask:
        tasks.append(
            HighwayNeatTask(
                job.env,
                job.overrides,
                job.seed,
                o["episodes"],
                o["validation_episodes"],
                o["workers"],
                job.simulator,
                o["progress_weight"],
            )
        )
        return tasks[-1]

    start = time.perf_counter()
    run = Evolution(
        out=out,
        seed=job.seed,
        algo="neat",
        opts=opts,
        given=set(job.options) | ({"generations"} if job.steps is not None else set()),
        identity={"level": "highway", "task": {"scenario": s.name, "overrides": job.overrides}},
        shipped_config=shipped_config_path("navtactic.highway", HighwayNeatOptions.shipped_config),
        resume=job.resume,
        make_task=make_task,
    )

    def describe(row: dict) -> str:
        return (
            f"gen {row['generation']} validation return {row['validation_return']:.2f}, "
            f"collisions {100 * row['validation_collision_rate']:.0f}%"
        )

    try:
        evolve(run, job.progress, describe)
    finally:
        run.close()
    task = tasks[-1]
    policy = HighwayNeatPolicy(run.best_genome(), task.observation_shape)
    policy.save(out)
    info = run.info()
    curve = info.pop("curve")
    from navtactic.artifacts import atomic_write_json

    atomic_write_json(out / "curve.json", curve)
    steps = curve[-1]["env_steps"] if curve else 0
    summary = {
        "algo": "neat",
        "env": job.env,
        "seed": job.seed,
        "out": str(out),
        "train_steps": int(steps),
        "train_seconds": round(info["train_seconds"], 3),
        "generations": info["generations"],
        "best_fitness": info["best_fitness"],
        "minutes": job.minutes,
        "simulator": job.simulator,
    }
    write_sidecar(
        out,
        kind="neat",
        config={k: v for k, v in opts.items() if k != "workers"},
        seed=job.seed,
        metrics={},
        extra={
            "level": "highway",
            "task": {"scenario": s.name, "overrides": job.overrides},
            "observation_shape": list(task.observation_shape),
            "train_steps": summary["train_steps"],
            "train_seconds": summary["train_seconds"],
            "generations": info["generations"],
            "wall_seconds": time.perf_counter() - start,
            "simulator": job.simulator,
        },
    )
    return policy, summary
