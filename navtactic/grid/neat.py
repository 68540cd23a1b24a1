"""NEAT on the grid task (thesis 3.4, Algorithm 2): the grid's fitness and encodings, and the NEAT policy.

Two learners share this code and differ in their defaults only (each option can be overridden):
``neat`` is our best setup (``fast.cfg``, the egocentric encoding, each generation judged on a
fresh 1,500 of the training grids), ``neat-thesis`` the thesis's configuration (``thesis.cfg``) and
its 144-input encoding as thesis 3.3 words it (``items``: each item layer holds its items only, not the
border cells), judged on all training grids.

Evolution, checkpoints and resume are the shared NEAT core's (:mod:`navtactic.learn.neat.core`);
the grid task (:class:`GridNeatTask`) gives it the fitness of 3.4 step 6 (every genome on the
training grids at once, in the numba kernel) and judges the generation's best on all training grids
and on the test grids (step 7; every generation, not every 100th, because it costs milliseconds);
neat-python reproduces and speciates (step 8).
"""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path
from typing import Any

import numpy as np

from navtactic.errors import PolicyFileError
from navtactic.grid.hyperneat import HyperNeatTask, Substrate
from navtactic.grid.neat_rollout import Encoding, grid_fitness, grid_rollout, max_returns
from navtactic.grid.world import GridSpec, GridWorld, shared_world
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import shipped_config_path
from navtactic.learn.neat.core import (  # noqa: F401  (CHECKPOINT, read_checkpoint: the run's files)
    CHECKPOINT,
    Evolution,
    evolve,
    read_checkpoint,
)
from navtactic.learn.neat.evaluator import CompiledNet, compile_genome, net_from_dict
from navtactic.learn.neat.options import NeatOptions

GENOME = "genome.json"
CPPN = "cppn.json"


# -- the policy -----------------------------------------------------------------------------------
class NeatPolicy:
    """A NEAT genome as a grid policy: argmax of the network's four outputs."""

    def __init__(
        self,
        kind: str,
        spec: GridSpec,
        genome: dict,
        encoding: str,
        config: dict | None = None,
        cppn: dict | None = None,
    ) -> None:
        self.kind, self.spec, self.genome, self.encoding_name = kind, spec, genome, encoding
        self.config = dict(config or {})
        self.cppn = cppn
        """HyperNEAT: the CPPN genome dict that painted ``genome`` (saved as ``cppn.json``); None for NEAT."""
        self.net = net_from_dict(genome)
        self._encoding: Encoding | None = None

    def encoding(self) -> Encoding:
        if self._encoding is None:
            self._encoding = Encoding(shared_world(self.spec), self.encoding_name)
        return self._encoding

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = self.encoding().from_obs(obs)
        return np.argmax(self.net.activate(x), axis=1)

    def save(self, directory: Path) -> None:
        directory = Path(directory)
        genome_io.save_genome_file(directory / GENOME, self.genome, self.net.num_inputs, self.encoding_name)
        if self.cppn is not None:
            genome_io.save_genome_file(
                directory / CPPN, self.cppn, self.cppn["num_inputs"], "cppn", self.cppn["num_outputs"]
            )
        from navtactic.learn.neat.report import write_network_reports

        write_network_reports(self.genome, self.net.num_inputs, directory)


def load(directory: Path, sidecar: dict) -> NeatPolicy:
    """Loader registered for the NEAT kinds: the JSON genome of a policy folder."""
    data = genome_io.load_genome_file(Path(directory) / GENOME, 4, Encoding.NAMES)
    spec = GridSpec.from_dict(sidecar["grid_spec"])
    expected = Encoding.input_count(spec, data["encoding"])
    if data["num_inputs"] != expected:
        raise PolicyFileError(
            f"NEAT genome {Path(directory) / GENOME} has {data['num_inputs']} inputs, but the "
            f"{data['encoding']} encoding of this grid has {expected}."
        )
    try:
        return NeatPolicy(sidecar["kind"], spec, data, data["encoding"], sidecar.get("config"))
    except ValueError as exc:
        raise PolicyFileError(f"NEAT genome {Path(directory) / GENOME} cannot be compiled: {exc}.") from None


# -- fitness --------------------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}
"""The fitness data of a worker process of :class:`FitnessPool` (set in the workers only)."""


def _init_worker(data: tuple) -> None:
    _WORKER["data"] = data


def _fitness(data: tuple, net: CompiledNet, sel: np.ndarray | None) -> tuple[float, float]:
    """(fitness, solved rate) on the training grids, or on the rows ``sel`` of them."""
    encoding, train, best = data
    if sel is not None:
        train, best = train[sel], best[sel]
    return grid_fitness(net, encoding, train, best)


def _worker_fitness(task: tuple[CompiledNet, np.ndarray | None]) -> tuple[float, float]:
    return _fitness(_WORKER["data"], *task)


class FitnessPool:
    """Fitness of many compiled genomes, spread over ``workers`` processes (1: in this process)."""

    def __init__(self, encoding: Encoding, train: np.ndarray, workers: int) -> None:
        self.data = (encoding, train, max_returns(encoding.world, train))
        self.pool = mp.get_context("fork").Pool(workers, _init_worker, (self.data,)) if workers > 1 else None

    def map(self, nets: list[CompiledNet], sel: np.ndarray | None = None) -> list[tuple[float, float]]:
        """Fitness of each net on all training grids, or on the rows ``sel`` of the training grids."""
        if self.pool is None:
            return [_fitness(self.data, n, sel) for n in nets]
        return self.pool.map(_worker_fitness, [(n, sel) for n in nets], chunksize=max(1, len(nets) // 16))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()


def _sample(seed: int, generation: int, n: int, size: int) -> np.ndarray | None:
    """Rows of the training grids that generation ``generation`` is judged on (None: all of them).

    Drawn from the run's seed and the generation alone, so a resumed run draws the same samples."""
    if size <= 0 or size >= n:
        return None
    rng = np.random.default_rng([int(seed), int(generation), 0x5A4D])
    return np.sort(rng.choice(n, size=size, replace=False))


def grid_config_path(name: str = "thesis.cfg") -> Path:
    """A NEAT config shipped for the grid: ``thesis.cfg`` (the thesis's settings) or ``fast.cfg``."""
    return shipped_config_path("navtactic.grid", name)


# -- the grid task for the NEAT core --------------------------------------------------------------
class GridNeatTask:
    """The grid's fitness for the NEAT core: each generation's genomes on the training grids (or on the
    generation's sample of them), its best on all training grids and on the test grids."""

    num_outputs = 4

    def __init__(
        self,
        encoding: Encoding,
        train_idx: np.ndarray,
        test_idx: np.ndarray,
        seed: int,
        train_sample: int,
        workers: int,
    ) -> None:
        self.encoding, self.train_idx, self.test_idx = encoding, train_idx, test_idx
        self.num_inputs = encoding.num_inputs
        self.seed, self.train_sample = seed, train_sample
        self.pool = FitnessPool(encoding, train_idx, workers)

    def sample(self, generation: int) -> np.ndarray | None:
        return _sample(self.seed, generation, len(self.train_idx), self.train_sample)

    def fitness(self, nets: list[CompiledNet], generation: int) -> list[float]:
        return [fit for fit, _ in self.pool.map(nets, self.sample(generation))]

    def judge(self, net: CompiledNet, generation: int, fitness: float) -> tuple[float, dict]:
        ((full, train_solved),) = self.pool.map([net])  # the run's best is judged on all training grids
        solved_rate = None  # no test grids: no test figure
        if len(self.test_idx):
            _, solved = grid_rollout(net, self.encoding, self.test_idx)
            solved_rate = float(solved.mean())
        row = {
            "grids_seen": generation + 1,
            "x_label": "generation",
            "solved_rate": solved_rate,
            "train_solved_rate": train_solved,
        }
        if self.sample(generation) is not None:
            row["sample_fitness"] = float(fitness)
        return full, row

    def close(self) -> None:
        self.pool.close()


def grid_evolution(
    job, world: GridWorld, train_idx: np.ndarray, test_idx: np.ndarray, options: type[NeatOptions]
) -> Evolution:
    """The NEAT core's run for a grid job (fresh, or from its checkpoint with ``job.resume``) with the learner's
    options model ``options`` (its defaults and its shipped config file)."""

    def make_task(opts: dict) -> GridNeatTask | HyperNeatTask:
        encoding = Encoding(world, opts["encoding"])
        substrate = None
        if job.algo == "hyperneat":  # checked before the grid task starts its worker processes
            substrate = Substrate.of(
                encoding,
                opts["substrate_hidden"],
                opts["hidden_activation"],
                opts["cppn_query"],
                opts["express_threshold"],
            )
        task = GridNeatTask(encoding, train_idx, test_idx, job.seed, opts["train_sample"], opts["workers"])
        return task if substrate is None else HyperNeatTask(task, substrate)

    return Evolution(
        out=Path(job.out),
        seed=job.seed,
        algo=job.algo,
        opts=options.resolve(job.options, job.algo),
        given=set(job.options),
        identity={"split": job.split_config(), "grid_spec": job.spec.to_dict()},
        shipped_config=grid_config_path(options.shipped_config),
        resume=job.resume,
        make_task=make_task,
    )


def grid_policy(run: Evolution, job) -> NeatPolicy:
    """The run's best genome (by its fitness on all training grids) as a policy; HyperNEAT's is the network
    its best CPPN paints, and carries the CPPN."""
    genome, cppn = run.best_genome(), None
    substrate = getattr(run.task, "substrate", None)
    if substrate is not None:
        cppn = {**genome, "num_outputs": run.task.num_outputs}
        best = run.pop.best_genome
        genome = substrate.genome_dict(compile_genome(best, run.config.genome_config), best.fitness)
    return NeatPolicy(
        job.algo, job.spec, genome, run.opts["encoding"], {k: v for k, v in run.opts.items() if k != "workers"}, cppn
    )


def train_neat(
    job, world: GridWorld, train_idx: np.ndarray, test_idx: np.ndarray, options: type[NeatOptions]
) -> tuple[NeatPolicy, dict]:
    """The grid's NEAT learners' trainer (see :func:`navtactic.learn.neat.core.evolve`), with the learner's
    options model; returns (NeatPolicy, info with curve, generations, ...)."""
    run = grid_evolution(job, world, train_idx, test_idx, options)

    def describe(row: dict) -> str:
        rate = "-" if row["solved_rate"] is None else f"{100 * row['solved_rate']:.1f}%"
        return f"gen {row['grids_seen']} fitness {row['fitness']:.3f} test {rate}"

    try:
        evolve(run, job.progress, describe)
    finally:
        run.close()
    return grid_policy(run, job), {**run.info(), "encoding": run.opts["encoding"]}
