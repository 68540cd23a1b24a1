"""NEAT on the grid task (thesis 3.4, Algorithm 2): evolve, checkpoint, resume, and the NEAT policy.

Two learners share this code and differ in their defaults only (each option can be overridden):
``neat`` is our best setup (``fast.cfg``, the egocentric encoding, each generation judged on a
fresh 1,500 of the training grids), ``neat-thesis`` the thesis's configuration (``thesis.cfg``) and
its 144-input encoding, judged on all training grids.

One generation (:meth:`Evolution.step`): compile every genome, run it on the training grids at once
(the fitness of 3.4 step 6), test the generation's best genome on the test grids (step 7; every
generation, not every 100th, because it costs milliseconds), then let neat-python reproduce and
speciate (step 8). Every ``checkpoint_every`` generations the whole state goes to
``checkpoint.json`` (atomically); ``--resume`` continues from it with the same random state, so a
resumed run equals an uninterrupted one. A run's random numbers come from its own states (Python's
``random`` through :class:`~navtactic.learn.runscope.RunRandom`, the genome config's generator), so
runs in one process, even alternating generation by generation, do not influence each other.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import multiprocessing as mp
import time
from pathlib import Path
from typing import Any

import neat
import numpy as np

from navtactic.artifacts import atomic_write_text, read_json
from navtactic.errors import NavtacticError
from navtactic.grid.world import GridSpec, GridWorld
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import config_from_text, config_text, load_config, shipped_config_path
from navtactic.learn.neat.evaluator import (
    CompiledNet,
    Encoding,
    compile_genome,
    compile_parts,
    grid_fitness,
    grid_rollout,
    max_returns,
)
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import RunRandom

CHECKPOINT = "checkpoint.json"
GENOME = "genome.json"
OPTIONS = {
    "generations": 100,
    "minutes": None,
    "neat_config": None,
    "encoding": "thesis",
    "weights_first": 0,
    "checkpoint_every": 10,
    "workers": 2,
    "neat_set": None,
    "train_sample": 0,
}
"""Every option of the NEAT learners with the defaults of ``neat-thesis``."""
ALGOS = {
    "neat": {"shipped_config": "fast.cfg", "options": {"encoding": "ego", "train_sample": 1500}},
    "neat-thesis": {"shipped_config": "thesis.cfg", "options": {}},
}
"""Each NEAT learner's config file (when ``neat_config`` is not given) and its own option defaults."""
STRUCTURAL = ("node_add_prob", "conn_add_prob", "node_delete_prob", "conn_delete_prob")


# -- the policy -----------------------------------------------------------------------------------
class NeatPolicy:
    """A NEAT genome as a grid policy: argmax of the network's four outputs."""

    def __init__(self, kind: str, spec: GridSpec, genome: dict, encoding: str, config: dict | None = None) -> None:
        self.kind, self.spec, self.genome, self.encoding_name = kind, spec, genome, encoding
        self.config = dict(config or {})
        self.net = net_from_dict(genome)
        self._encoding: Encoding | None = None

    def encoding(self) -> Encoding:
        if self._encoding is None:
            self._encoding = Encoding(GridWorld(self.spec), self.encoding_name)
        return self._encoding

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = self.encoding().from_obs(obs)
        return np.argmax(self.net.activate(x), axis=1)

    def save(self, directory: Path) -> None:
        directory = Path(directory)
        genome_io.save_genome_file(directory / GENOME, self.genome, self.net.num_inputs, self.encoding_name)
        from navtactic.learn.neat.report import write_network_reports

        write_network_reports(self.genome, self.net.num_inputs, directory)


def net_from_dict(genome: dict) -> CompiledNet:
    num_inputs = genome.get("num_inputs") or max(-c["in"] for c in genome["connections"] if c["in"] < 0)
    return compile_parts(
        num_inputs,
        [0, 1, 2, 3],
        {n["key"]: (n["bias"], n["response"], n["activation"], n["aggregation"]) for n in genome["nodes"]},
        [(c["in"], c["out"], c["weight"]) for c in genome["connections"] if c["enabled"]],
    )


def load(directory: Path, sidecar: dict) -> NeatPolicy:
    """Loader registered for the NEAT kinds: the JSON genome of a policy folder."""
    data = genome_io.load_genome_file(Path(directory) / GENOME)
    spec = GridSpec.from_dict(sidecar["grid_spec"])
    expected = Encoding.input_count(spec, data["encoding"])
    if data["num_inputs"] != expected:
        raise NavtacticError(
            f"NEAT genome {Path(directory) / GENOME} has {data['num_inputs']} inputs, but the "
            f"{data['encoding']} encoding of this grid has {expected}."
        )
    try:
        return NeatPolicy(sidecar["kind"], spec, data, data["encoding"], sidecar.get("config"))
    except ValueError as exc:
        raise NavtacticError(f"NEAT genome {Path(directory) / GENOME} cannot be compiled: {exc}.") from None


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


# -- checkpoints ----------------------------------------------------------------------------------
def _next(counter: itertools.count) -> tuple[int, itertools.count]:
    value = next(counter)
    return value, itertools.count(value)


def save_checkpoint(path: Path, pop: neat.Population, rand: RunRandom, state: dict) -> None:
    """Everything a run needs to go on: population, species, counters, random states, best, curve."""
    gc = pop.config.genome_config
    gid, pop.reproduction.genome_indexer = _next(pop.reproduction.genome_indexer)
    sid, pop.species.indexer = _next(pop.species.indexer)
    node_next = None
    if gc.node_indexer is not None:
        node_next, gc.node_indexer = _next(gc.node_indexer)
    tracker = pop.reproduction.innovation_tracker
    species = [
        {
            "key": s.key,
            "created": s.created,
            "last_improved": s.last_improved,
            "representative": s.representative.key,
            "members": sorted(s.members),
            "fitness": s.fitness,
            "adjusted_fitness": s.adjusted_fitness,
            "fitness_history": s.fitness_history,
        }
        for s in pop.species.species.values()
    ]
    rstate = rand.state
    data = {
        "format": genome_io.CHECKPOINT_FORMAT,
        "version": genome_io.VERSION,
        **state,
        "generation": pop.generation,
        "population": [genome_io.genome_to_dict(g) for g in pop.population.values()],
        "species": species,
        "species_threshold": pop.species.threshold,
        "next_species_id": sid,
        "next_genome_id": gid,
        "next_node_id": node_next,
        "innovation_counter": tracker.global_counter,
        "generation_innovations": [[*k, v] for k, v in tracker.generation_innovations.items()],
        "random_state": [rstate[0], list(rstate[1]), rstate[2]],
        "gene_rng_state": gc.rng.bit_generator.state,
        "best_genome": genome_io.genome_to_dict(pop.best_genome) if pop.best_genome is not None else None,
    }
    # compact JSON: the C encoder, a fraction of a second for 150 genomes of 600 links
    atomic_write_text(path, json.dumps(data, separators=(",", ":")))


def read_checkpoint(path: Path) -> dict:
    data = read_json(path, "NEAT checkpoint")
    if not isinstance(data, dict) or data.get("format") != genome_io.CHECKPOINT_FORMAT:
        raise NavtacticError(
            f"{path} is not a navtactic NEAT checkpoint (no format {genome_io.CHECKPOINT_FORMAT!r})."
        )
    if data.get("version") != genome_io.VERSION:
        raise NavtacticError(
            f"NEAT checkpoint {path} has version {data.get('version')!r}, not {genome_io.VERSION}."
        )
    need = (
        "config_text",
        "config_sha",
        "generation",
        "population",
        "species",
        "random_state",
        "gene_rng_state",
        "options",
        "seed",
    )
    missing = [k for k in need if k not in data]
    if missing:
        raise NavtacticError(f"NEAT checkpoint {path} is corrupt: it misses {', '.join(missing)}.")
    if hashlib.sha256(data["config_text"].encode()).hexdigest() != data["config_sha"]:
        raise NavtacticError(f"NEAT checkpoint {path} is corrupt: its config does not match its checksum.")
    return data


def restore_population(data: dict, config: neat.Config, path: Path) -> tuple[neat.Population, RunRandom]:
    """A neat-python Population and the run's random state exactly as :func:`save_checkpoint` saw them."""
    gc = config.genome_config
    try:
        num_inputs = gc.num_inputs
        population = {}
        for g in data["population"]:
            genome_io.check_genes(g, num_inputs, gc.output_keys)
            population[g["key"]] = genome_io.genome_from_dict(g, config.genome_type, gc)
        species_set = config.species_set_type(config.species_set_config, neat.reporting.ReporterSet())
        for s in data["species"]:
            sp = neat.species.Species(s["key"], s["created"])
            sp.last_improved, sp.fitness, sp.adjusted_fitness = (
                s["last_improved"],
                s["fitness"],
                s["adjusted_fitness"],
            )
            sp.fitness_history = list(s["fitness_history"])
            sp.representative = population[s["representative"]]
            sp.members = {m: population[m] for m in s["members"]}
            species_set.species[sp.key] = sp
            for m in s["members"]:
                species_set.genome_to_species[m] = sp.key
        species_set.threshold = float(data["species_threshold"])
        species_set.indexer = itertools.count(int(data["next_species_id"]))
        pop = neat.Population(config, (population, species_set, int(data["generation"])))
        pop.reproduction.genome_indexer = itertools.count(int(data["next_genome_id"]))
        tracker = pop.reproduction.innovation_tracker
        tracker.global_counter = int(data["innovation_counter"])
        tracker.generation_innovations = {(a, b, t): v for a, b, t, v in data["generation_innovations"]}
        gc.innovation_tracker = tracker
        gc.node_indexer = None if data["next_node_id"] is None else itertools.count(int(data["next_node_id"]))
        if data.get("best_genome") is not None:
            genome_io.check_genes(data["best_genome"], num_inputs, gc.output_keys)
            pop.best_genome = genome_io.genome_from_dict(data["best_genome"], config.genome_type, gc)
        v, state, gauss = data["random_state"]
        rand = RunRandom(state=(v, tuple(state), gauss))
        gc.rng = np.random.default_rng()
        gc.rng.bit_generator.state = data["gene_rng_state"]
    except (KeyError, TypeError, ValueError, AssertionError) as exc:
        raise NavtacticError(f"NEAT checkpoint {path} is corrupt: {exc.__class__.__name__} {exc}.") from None
    return pop, rand


# -- options --------------------------------------------------------------------------------------
def resolve_options(algo: str, options: dict) -> dict:
    """The learner's defaults under the given options, checked."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise NavtacticError(f"{algo} does not take {', '.join(unknown)}.")
    opts = {**OPTIONS, **ALGOS[algo]["options"], **options}
    if opts["encoding"] not in Encoding.NAMES:
        raise NavtacticError(f"unknown encoding {opts['encoding']!r}; choose {', '.join(Encoding.NAMES)}.")
    if opts["neat_config"] is not None:  # a path; kept as text so checkpoints and sidecars are JSON
        opts["neat_config"] = str(opts["neat_config"])
    # named as the user gives them: flags (--checkpoint-every) or --set keys (train_sample)
    names = {"generations": "--generations", "checkpoint_every": "--checkpoint-every", "workers": "--workers",
             "weights_first": "--weights-first", "train_sample": "train_sample"}
    for key, name in names.items():
        if isinstance(opts[key], bool) or not isinstance(opts[key], int):
            raise NavtacticError(f"{name} takes a whole number, not {opts[key]!r}.")
        least = 0 if key in ("weights_first", "train_sample") else 1
        if opts[key] < least:
            raise NavtacticError(f"{name} must be at least {least}, not {opts[key]}.")
    return opts


def parse_overrides(items: list[str] | None) -> dict[str, dict[str, str]]:
    """``Section.key=value`` strings (``--neat-set``) as the nested dict ``load_config`` takes."""
    out: dict[str, dict[str, str]] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        section, dot, key = name.strip().partition(".")
        if not sep or not dot or not key:
            raise NavtacticError(
                f"--neat-set takes Section.key=value (e.g. GridGenome.node_add_prob=0.5), not {item!r}."
            )
        out.setdefault(section, {})[key] = value.strip()
    return out


def _sample(seed: int, generation: int, n: int, size: int) -> np.ndarray | None:
    """Rows of the training grids that generation ``generation`` is judged on (None: all of them).

    Drawn from the run's seed and the generation alone, so a resumed run draws the same samples."""
    if size <= 0 or size >= n:
        return None
    rng = np.random.default_rng([int(seed), int(generation), 0x5A4D])
    return np.sort(rng.choice(n, size=size, replace=False))


# -- training -------------------------------------------------------------------------------------
class Evolution:
    """One NEAT run: its population, random states and fitness pool, advanced a generation at a time.

    Built fresh from a job, or from the job's checkpoint with ``job.resume``. :meth:`close` ends the
    fitness pool's worker processes.
    """

    def __init__(self, job, world: GridWorld, train_idx: np.ndarray, test_idx: np.ndarray) -> None:
        self.job, self.out = job, Path(job.out)
        self.ckpt_path = self.out / CHECKPOINT
        opts = resolve_options(job.algo, job.options)
        data = self._checkpoint() if job.resume else None
        if data is not None:
            saved = data["options"]
            opts = {
                **saved,
                "generations": opts["generations"] if "generations" in job.options else saved["generations"],
                "minutes": opts["minutes"],
                "workers": opts["workers"],
            }
        self.opts = opts
        self.encoding = Encoding(world, opts["encoding"])
        n_inputs = self.encoding.num_inputs
        if data is None:
            overrides = parse_overrides(opts["neat_set"])
            path = opts["neat_config"]
            if path is None:  # a shipped file is written for 144 inputs; the encoding decides
                path = shipped_config_path(ALGOS[job.algo]["shipped_config"])
                overrides.setdefault("GridGenome", {}).setdefault("num_inputs", str(n_inputs))
            # the run goes on from the resolved text, so a resumed run reads exactly what this one read
            self.text = config_text(load_config(path, n_inputs, overrides))
            self.config = config_from_text(self.text, n_inputs, str(path))
            self.random = RunRandom(job.seed)
            self.config.genome_config.rng = np.random.default_rng(job.seed)
            with self.random.active():
                self.pop = neat.Population(self.config)
            self.curve: list[dict] = []
            seconds = 0.0
        else:
            self.text = data["config_text"]
            self.config = config_from_text(self.text, n_inputs, str(self.ckpt_path))
            self.pop, self.random = restore_population(data, self.config, self.ckpt_path)
            self.curve, seconds = data["curve"], data["seconds"]
        self.resumed = data is not None
        gc = self.config.genome_config
        self.structural = {k: getattr(gc, k) for k in STRUCTURAL}
        self.train_idx, self.test_idx = train_idx, test_idx
        self.fitness = FitnessPool(self.encoding, train_idx, opts["workers"])
        self.started = time.perf_counter() - seconds

    def _checkpoint(self) -> dict:
        """The job's checkpoint, read and checked to be of this run."""
        job = self.job
        if not self.ckpt_path.is_file():
            raise NavtacticError(f"--resume: {self.out} holds no NEAT checkpoint ({CHECKPOINT}).")
        data = read_checkpoint(self.ckpt_path)
        if (
            data["seed"] != job.seed
            or data.get("split") != job.split_config()
            or data.get("grid_spec") != job.spec.to_dict()
            or data.get("algo", job.algo) != job.algo
        ):
            raise NavtacticError(
                f"--resume: the checkpoint in {self.out} is of another run ({data.get('algo', job.algo)}, seed "
                f"{data['seed']}, split {data.get('split')}); give the same algorithm, seed, split and grid options."
            )
        return data

    @property
    def generation(self) -> int:
        return self.pop.generation

    def step(self) -> dict:
        """Evolve one generation; return its curve row (and checkpoint when one is due)."""
        pop, config, gc, opts = self.pop, self.config, self.config.genome_config, self.opts
        with self.random.active():
            weights_only = pop.generation < opts["weights_first"]
            for k, v in self.structural.items():
                setattr(gc, k, 0.0 if weights_only else v)
            # steps 1-6: every genome on every training grid (or on this generation's sample of them)
            genomes = list(pop.population.values())
            sel = _sample(self.job.seed, pop.generation, len(self.train_idx), opts["train_sample"])
            results = self.fitness.map([compile_genome(g, gc) for g in genomes], sel)
            for g, (fit, _) in zip(genomes, results, strict=True):
                g.fitness = fit
            best_i = max(range(len(genomes)), key=lambda i: genomes[i].fitness)
            best = genomes[best_i]
            sample_fitness = best.fitness
            if sel is not None:  # the run's best is judged on all training grids
                (results[best_i],) = self.fitness.map([compile_genome(best, gc)])
            best_fitness = results[best_i][0]
            if pop.best_genome is None or best_fitness > pop.best_genome.fitness:
                pop.best_genome = copy.deepcopy(best)
                pop.best_genome.fitness = best_fitness
            # step 7: the generation's best genome on the test grids (no test grids: no test figure)
            solved_rate = None
            if len(self.test_idx):
                _, solved = grid_rollout(compile_genome(best, gc), self.encoding, self.test_idx)
                solved_rate = float(solved.mean())
            row = {
                "grids_seen": pop.generation + 1,
                "x_label": "generation",
                "solved_rate": solved_rate,
                "fitness": float(best_fitness),
                "train_solved_rate": results[best_i][1],
                "mean_fitness": float(np.mean([g.fitness for g in genomes])),
                "species": len(pop.species.species),
                "nodes": len(best.nodes),
                "links": sum(c.enabled for c in best.connections.values()),
                "seconds": round(time.perf_counter() - self.started, 3),
            }
            if sel is not None:
                row["sample_fitness"] = float(sample_fitness)
            self.curve.append(row)
            # step 8: the next generation
            pop.population = pop.reproduction.reproduce(config, pop.species, config.pop_size, pop.generation)
            if not pop.species.species:
                pop.population = pop.reproduction.create_new(config.genome_type, gc, config.pop_size)
            pop.species.speciate(config, pop.population, pop.generation)
            pop.generation += 1
            for k, v in self.structural.items():
                setattr(gc, k, v)
        if pop.generation % opts["checkpoint_every"] == 0:
            self.save_checkpoint()
        return row

    def save_checkpoint(self) -> None:
        text = self.text
        save_checkpoint(self.ckpt_path, self.pop, self.random, {
            "config_text": text,
            "config_sha": hashlib.sha256(text.encode()).hexdigest(),
            "algo": self.job.algo,
            "options": {k: v for k, v in self.opts.items() if k not in ("minutes", "workers")},
            "seed": self.job.seed,
            "split": self.job.split_config(),
            "grid_spec": self.job.spec.to_dict(),
            "curve": self.curve,
            "seconds": time.perf_counter() - self.started,
        })

    def policy(self) -> NeatPolicy:
        """The run's best genome (by its fitness on all training grids) as a policy."""
        return NeatPolicy(
            self.job.algo,
            self.job.spec,
            {**genome_io.genome_to_dict(self.pop.best_genome), "num_inputs": self.encoding.num_inputs},
            self.opts["encoding"],
            {k: v for k, v in self.opts.items() if k != "workers"},
        )

    def info(self) -> dict:
        best = self.pop.best_genome
        return {
            "train_seconds": time.perf_counter() - self.started,
            "curve": self.curve,
            "generations": self.pop.generation,
            "best_fitness": best.fitness,
            "best_nodes": len(best.nodes),
            "best_links": sum(c.enabled for c in best.connections.values()),
            "encoding": self.opts["encoding"],
            "resumed": self.resumed,
            "checkpoint": CHECKPOINT,
        }

    def close(self) -> None:
        self.fitness.close()


def train_neat(job, world: GridWorld, train_idx: np.ndarray, test_idx: np.ndarray):
    """Trainer registered for the NEAT learners: evolve until ``generations``, or until ``minutes`` of
    wall time have passed (a fresh run makes at least one generation, so it has a best genome);
    returns (NeatPolicy, info with curve, generations, ...). A resumed run that already has its
    generations (killed after its last checkpoint) is finished from the checkpoint."""
    run = Evolution(job, world, train_idx, test_idx)
    try:
        target, minutes = run.opts["generations"], run.opts["minutes"]
        deadline = None if minutes is None else time.perf_counter() + 60.0 * float(minutes)
        with TrainingProgress(job.progress, "NEAT generations", target, run.generation) as bar:
            while run.generation < target and (
                run.pop.best_genome is None or deadline is None or time.perf_counter() < deadline
            ):
                row = run.step()
                rate = "-" if row["solved_rate"] is None else f"{100 * row['solved_rate']:.1f}%"
                bar.advance(f"gen {row['grids_seen']} fitness {row['fitness']:.3f} test {rate}")
        run.save_checkpoint()
    finally:
        run.close()
    atomic_write_text(run.out / "neat.cfg", run.text)
    return run.policy(), run.info()
