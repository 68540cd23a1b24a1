"""The NEAT core that both tactical levels share: evolution, checkpoints and resume, for any task.

A task (:class:`NeatTask`) supplies what is particular to it: the network's input and output counts,
the fitness of a generation's compiled networks, how the generation's best is judged for the curve,
and what identifies the task in a checkpoint. This module does the rest with neat-python and our
genome, species and reproduction classes (:mod:`~navtactic.learn.neat.genome`,
:mod:`~navtactic.learn.neat.species`, :mod:`~navtactic.learn.neat.reproduction`, named by the config
that :mod:`~navtactic.learn.neat.config` loads): one generation at a time (:meth:`Evolution.step`), the
run's best genome, the whole state in ``checkpoint.json`` every ``checkpoint_every`` generations
(atomically), and ``--resume`` from it with the same random states, so a resumed run equals an
uninterrupted one. A run's random numbers come from its own states (Python's ``random`` through
:class:`~navtactic.learn.runscope.RunRandom`, the genome config's generator), so runs in one process,
even alternating generation by generation, do not influence each other.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import neat
import numpy as np

from navtactic.artifacts import atomic_write_text, read_json
from navtactic.errors import NavtacticError
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import config_from_text, config_text, load_config
from navtactic.learn.neat.evaluator import CompiledNet, compile_genome
from navtactic.learn.neat.genome import enabled_links
from navtactic.learn.progress import TrainingProgress
from navtactic.learn.runscope import RunRandom

CHECKPOINT = "checkpoint.json"
CORE_OPTIONS = {
    "generations": 100,
    "minutes": None,
    "neat_config": None,
    "weights_first": 0,
    "checkpoint_every": 10,
    "workers": 2,
    "neat_set": None,
}
"""The options every NEAT learner has, with their defaults (a task adds its own)."""
STRUCTURAL = ("node_add_prob", "conn_add_prob", "node_delete_prob", "conn_delete_prob")


class NeatTask(Protocol):
    """What a task gives the NEAT core."""

    num_inputs: int
    num_outputs: int

    def fitness(self, nets: list[CompiledNet], generation: int) -> list[float]:
        """The fitness of each network of generation ``generation`` (the same test for every one)."""

    def judge(self, net: CompiledNet, generation: int, fitness: float) -> tuple[float, dict]:
        """The generation's best network: the fitness the run's best genome is chosen by, and the
        task's figures for the generation's curve row."""

    def close(self) -> None:
        """End worker processes."""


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
        raise NavtacticError(f"{path} is not a navtactic NEAT checkpoint (no format {genome_io.CHECKPOINT_FORMAT!r}).")
    if data.get("version") != genome_io.VERSION:
        raise NavtacticError(f"NEAT checkpoint {path} has version {data.get('version')!r}, not {genome_io.VERSION}.")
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


def check_whole_numbers(opts: dict, names: dict[str, str], at_least_zero: tuple[str, ...] = ()) -> None:
    """Options that must be whole numbers of at least 1 (or 0, for ``at_least_zero``), named as the
    user gives them."""
    for key, name in names.items():
        if isinstance(opts[key], bool) or not isinstance(opts[key], int):
            raise NavtacticError(f"{name} takes a whole number, not {opts[key]!r}.")
        least = 0 if key in at_least_zero else 1
        if opts[key] < least:
            raise NavtacticError(f"{name} must be at least {least}, not {opts[key]}.")


class Evolution:
    """One NEAT run of a task: its population, random states and the task, a generation at a time.

    ``identity`` (JSON) names the task's setting; a checkpoint of another setting, seed or algorithm is
    refused. ``make_task(opts)`` builds the task from the resolved options (on resume: the options the
    run started with, except ``generations`` when ``given``, and ``minutes`` and ``workers``).
    :meth:`close` closes the task.
    """

    def __init__(
        self,
        *,
        out: Path,
        seed: int,
        algo: str,
        opts: dict,
        given: set[str],
        identity: dict,
        shipped_config: Path,
        resume: bool,
        make_task: Callable[[dict], NeatTask],
    ) -> None:
        self.out, self.seed, self.algo, self.identity = Path(out), int(seed), algo, identity
        self.ckpt_path = self.out / CHECKPOINT
        data = self._checkpoint() if resume else None
        if data is not None:
            saved = data["options"]
            opts = {
                **saved,
                "generations": opts["generations"] if "generations" in given else saved["generations"],
                "minutes": opts["minutes"],
                "workers": opts["workers"],
            }
        self.opts = opts
        self.task = make_task(opts)
        n_inputs, n_outputs = self.task.num_inputs, self.task.num_outputs
        if data is None:
            overrides = parse_overrides(opts["neat_set"])
            path = opts["neat_config"]
            if path is None:  # a shipped file is written for one input count; the task decides
                path = shipped_config
                overrides.setdefault("GridGenome", {}).setdefault("num_inputs", str(n_inputs))
                overrides["GridGenome"].setdefault("num_outputs", str(n_outputs))
            # the run goes on from the resolved text, so a resumed run reads exactly what this one read
            self.text = config_text(load_config(path, n_inputs, overrides, n_outputs))
            self.config = config_from_text(self.text, n_inputs, str(path), n_outputs)
            self.random = RunRandom(seed)
            self.config.genome_config.rng = np.random.default_rng(seed)
            with self.random.active():
                self.pop = neat.Population(self.config)
            self.curve: list[dict] = []
            seconds = 0.0
        else:
            self.text = data["config_text"]
            self.config = config_from_text(self.text, n_inputs, str(self.ckpt_path), n_outputs)
            self.pop, self.random = restore_population(data, self.config, self.ckpt_path)
            self.curve, seconds = data["curve"], data["seconds"]
        self.resumed = data is not None
        gc = self.config.genome_config
        self.structural = {k: getattr(gc, k) for k in STRUCTURAL}
        self.started = time.perf_counter() - seconds

    def _checkpoint(self) -> dict:
        """The run's checkpoint, read and checked to be of this run."""
        if not self.ckpt_path.is_file():
            raise NavtacticError(f"--resume: {self.out} holds no NEAT checkpoint ({CHECKPOINT}).")
        data = read_checkpoint(self.ckpt_path)
        same = (
            data["seed"] == self.seed
            and data.get("algo", self.algo) == self.algo
            and all(data.get(k) == v for k, v in self.identity.items())
        )
        if not same:
            setting = ", ".join(f"{k} {data.get(k)}" for k in self.identity)
            raise NavtacticError(
                f"--resume: the checkpoint in {self.out} is of another run ({data.get('algo', self.algo)}, seed "
                f"{data['seed']}, {setting}); give the same algorithm, seed and task options."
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
            genomes = list(pop.population.values())
            fitness = self.task.fitness([compile_genome(g, gc) for g in genomes], pop.generation)
            for g, fit in zip(genomes, fitness, strict=True):
                g.fitness = float(fit)
            best = genomes[max(range(len(genomes)), key=lambda i: genomes[i].fitness)]
            best_fitness, figures = self.task.judge(compile_genome(best, gc), pop.generation, best.fitness)
            if pop.best_genome is None or best_fitness > pop.best_genome.fitness:
                pop.best_genome = copy.deepcopy(best)
                pop.best_genome.fitness = best_fitness
            row = {
                **figures,
                "fitness": float(best_fitness),
                "mean_fitness": float(np.mean([g.fitness for g in genomes])),
                "species": len(pop.species.species),
                "nodes": len(best.nodes),
                "links": enabled_links(best),
                "seconds": round(time.perf_counter() - self.started, 3),
            }
            self.curve.append(row)
            # the next generation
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
        save_checkpoint(
            self.ckpt_path,
            self.pop,
            self.random,
            {
                "config_text": text,
                "config_sha": hashlib.sha256(text.encode()).hexdigest(),
                "algo": self.algo,
                "options": {k: v for k, v in self.opts.items() if k not in ("minutes", "workers")},
                "seed": self.seed,
                **self.identity,
                "curve": self.curve,
                "seconds": time.perf_counter() - self.started,
            },
        )

    def best_genome(self) -> dict:
        """The run's best genome (by the fitness :meth:`NeatTask.judge` gave it) as JSON."""
        return {**genome_io.genome_to_dict(self.pop.best_genome), "num_inputs": self.task.num_inputs}

    def info(self) -> dict:
        best = self.pop.best_genome
        return {
            "train_seconds": time.perf_counter() - self.started,
            "curve": self.curve,
            "generations": self.pop.generation,
            "best_fitness": best.fitness,
            "best_nodes": len(best.nodes),
            "best_links": enabled_links(best),
            "resumed": self.resumed,
            "checkpoint": CHECKPOINT,
        }

    def close(self) -> None:
        self.task.close()


def evolve(run: Evolution, progress: bool, describe: Callable[[dict], str]) -> None:
    """Evolve until ``generations``, or until ``minutes`` of the run's training time have passed (counted
    across resumes; a fresh run makes at least one generation, so it has a best genome), with a progress
    bar; checkpoint at the end and write the resolved config as ``neat.cfg``. A resumed run that already
    has its generations or its minutes (killed after its last checkpoint) is finished from the checkpoint."""
    target, minutes = run.opts["generations"], run.opts["minutes"]
    deadline = None if minutes is None else run.started + 60.0 * float(minutes)
    with TrainingProgress(progress, "NEAT generations", target, run.generation) as bar:
        while run.generation < target and (
            run.pop.best_genome is None or deadline is None or time.perf_counter() < deadline
        ):
            bar.advance(describe(run.step()))
    run.save_checkpoint()
    atomic_write_text(run.out / "neat.cfg", run.text)
