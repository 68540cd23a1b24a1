"""NEAT on the grid task (thesis 3.4, Algorithm 2): evolve, checkpoint, resume, and the NEAT policy.

One generation: compile every genome, run it on all training grids at once (the fitness of 3.4
step 6), test the generation's best genome on the test grids (step 7; every generation, not every
100th, because it costs milliseconds), then let neat-python reproduce and speciate (step 8).
Every ``checkpoint_every`` generations the whole state goes to ``checkpoint.json`` (atomically);
``--resume`` continues from it with the same random state, so a resumed run equals an uninterrupted one.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import multiprocessing as mp
import random
import time
from pathlib import Path
from typing import Any

import neat
import numpy as np

from navtactic.artifacts import atomic_write_json, atomic_write_text, read_json
from navtactic.errors import NavtacticError
from navtactic.grid.world import GridSpec, GridWorld
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import GridGenome, config_text, load_config
from navtactic.learn.neat.evaluator import (
    CompiledNet,
    Encoding,
    compile_genome,
    compile_parts,
    grid_rollout,
    max_returns,
)

CHECKPOINT = "checkpoint.json"
GENOME = "genome.json"
THESIS_RESULT = 0.6996
"""The thesis's final NEAT result value on the 2,500 test grids (Table 4.24, combination 1-2-3)."""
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
STRUCTURAL = ("node_add_prob", "conn_add_prob", "node_delete_prob", "conn_delete_prob")


# -- the policy -----------------------------------------------------------------------------------
class NeatPolicy:
    """A NEAT genome as a grid policy: argmax of the network's four outputs."""

    kind = "neat"

    def __init__(self, spec: GridSpec, genome: dict, encoding: str, config: dict | None = None) -> None:
        self.spec, self.genome, self.encoding_name = spec, genome, encoding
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
        atomic_write_json(
            directory / GENOME,
            {
                "format": genome_io.GENOME_FORMAT,
                "version": genome_io.VERSION,
                "num_inputs": self.net.num_inputs,
                "output_keys": [0, 1, 2, 3],
                "encoding": self.encoding_name,
                **self.genome,
            },
        )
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
    """Loader registered for kind 'neat': the JSON genome of a policy folder."""
    data = genome_io.load_genome_file(Path(directory) / GENOME)
    spec = GridSpec.from_dict(sidecar["grid_spec"])
    expected = Encoding.input_count(spec, data["encoding"])
    if data["num_inputs"] != expected:
        raise NavtacticError(
            f"NEAT genome {Path(directory) / GENOME} has {data['num_inputs']} inputs, but the "
            f"{data['encoding']} encoding of this grid has {expected}."
        )
    try:
        return NeatPolicy(spec, data, data["encoding"], sidecar.get("config"))
    except ValueError as exc:
        raise NavtacticError(f"NEAT genome {Path(directory) / GENOME} cannot be compiled: {exc}.") from None


# -- parallel fitness -----------------------------------------------------------------------------
_WORKER: dict[str, Any] = {}


def _init_worker(encoding: Encoding, train: np.ndarray, best: np.ndarray) -> None:
    _WORKER.update(encoding=encoding, train=train, best=best)


def _fitness(task: tuple[CompiledNet, np.ndarray | None]) -> tuple[float, float]:
    """(fitness, solved rate) on the training grids, or on the rows ``sel`` of them."""
    net, sel = task
    w = _WORKER
    grids, best = (w["train"], w["best"]) if sel is None else (w["train"][sel], w["best"][sel])
    returns, solved = grid_rollout(net, w["encoding"], grids)
    return float(returns.sum() / best.sum()), float(solved.mean())


class FitnessPool:
    """Fitness of many compiled genomes, spread over ``workers`` processes (1: in this process)."""

    def __init__(self, encoding: Encoding, train: np.ndarray, workers: int) -> None:
        args = (encoding, train, max_returns(encoding.world, train))
        _init_worker(*args)
        self.pool = mp.get_context("fork").Pool(workers, _init_worker, args) if workers > 1 else None

    def map(self, nets: list[CompiledNet], sel: np.ndarray | None = None) -> list[tuple[float, float]]:
        """Fitness of each net on all training grids, or on the rows ``sel`` of the training grids."""
        tasks = [(n, sel) for n in nets]
        if self.pool is None:
            return [_fitness(t) for t in tasks]
        return self.pool.map(_fitness, tasks, chunksize=max(1, len(nets) // 16))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()


# -- checkpoints ----------------------------------------------------------------------------------
def _next(counter: itertools.count) -> tuple[int, itertools.count]:
    value = next(counter)
    return value, itertools.count(value)


def save_checkpoint(path: Path, pop: neat.Population, state: dict) -> None:
    """Everything a run needs to go on: population, species, counters, random state, best, curve."""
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
    rstate = random.getstate()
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
        "gene_rng_state": GridGenome.rng.bit_generator.state,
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


def restore_population(data: dict, config: neat.Config, path: Path) -> neat.Population:
    """A neat-python Population in exactly the state :func:`save_checkpoint` saw."""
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
        random.setstate((v, tuple(state), gauss))
        GridGenome.rng = np.random.default_rng()
        GridGenome.rng.bit_generator.state = data["gene_rng_state"]
    except (KeyError, TypeError, ValueError, AssertionError) as exc:
        raise NavtacticError(f"NEAT checkpoint {path} is corrupt: {exc.__class__.__name__} {exc}.") from None
    return pop


# -- training -------------------------------------------------------------------------------------
def resolve_options(options: dict) -> dict:
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise NavtacticError(f"the NEAT learner does not take {', '.join(unknown)}.")
    opts = {**OPTIONS, **options}
    if opts["encoding"] not in Encoding.NAMES:
        raise NavtacticError(f"unknown encoding {opts['encoding']!r}; choose {', '.join(Encoding.NAMES)}.")
    if opts["neat_config"] is not None:  # a path; kept as text so checkpoints and sidecars are JSON
        opts["neat_config"] = str(opts["neat_config"])
    if int(opts["train_sample"]) < 0:
        raise NavtacticError(f"train_sample must not be negative, not {opts['train_sample']}.")
    for name in ("generations", "checkpoint_every", "workers"):
        if int(opts[name]) < 1:
            raise NavtacticError(f"{name.replace('_', '-')} must be at least 1, not {opts[name]}.")
    if int(opts["weights_first"]) < 0:
        raise NavtacticError(f"weights-first must not be negative, not {opts['weights_first']}.")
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


def _config_from_text(text: str, num_inputs: int) -> neat.Config:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "resumed.cfg"
        p.write_text(text, encoding="utf-8")
        return load_config(p, num_inputs)


def train_neat(job, world: GridWorld, train_idx: np.ndarray, test_idx: np.ndarray):
    """Trainer registered for algo 'neat': returns (NeatPolicy, info with curve, generations, ...)."""
    opts = resolve_options(job.options)
    out = Path(job.out)
    ckpt_path = out / CHECKPOINT
    data = None
    if job.resume:
        if not ckpt_path.is_file():
            raise NavtacticError(f"--resume: {out} holds no NEAT checkpoint ({CHECKPOINT}).")
        data = read_checkpoint(ckpt_path)
        if (
            data["seed"] != job.seed
            or data.get("split") != job.split_config()
            or data.get("grid_spec") != job.spec.to_dict()
        ):
            raise NavtacticError(
                f"--resume: the checkpoint in {out} is of another run (seed {data['seed']}, split "
                f"{data.get('split')}); give the same seed, split and grid options."
            )
        saved = data["options"]
        opts = {
            **saved,
            "generations": opts["generations"] if "generations" in job.options else saved["generations"],
            "minutes": opts["minutes"],
            "workers": opts["workers"],
        }
    encoding = Encoding(world, opts["encoding"])
    if data is None:
        overrides = parse_overrides(opts["neat_set"])
        if opts["neat_config"] is None:  # the shipped file is written for 144 inputs; the encoding decides
            overrides.setdefault("GridGenome", {}).setdefault("num_inputs", str(encoding.num_inputs))
        config = load_config(opts["neat_config"], encoding.num_inputs, overrides)
        text = config_text(config)
        # the run goes on from the resolved text, so a resumed run reads exactly what this one read
        config = _config_from_text(text, encoding.num_inputs)
        random.seed(job.seed)
        GridGenome.rng = np.random.default_rng(job.seed)
        pop = neat.Population(config)
        state = {"curve": [], "seconds": 0.0, "first_pass": None}
    else:
        text = data["config_text"]
        config = _config_from_text(text, encoding.num_inputs)
        pop = restore_population(data, config, ckpt_path)
        state = {"curve": data["curve"], "seconds": data["seconds"], "first_pass": data["first_pass"]}
    gc = config.genome_config
    structural = {k: getattr(gc, k) for k in STRUCTURAL}
    fitness_pool = FitnessPool(encoding, train_idx, int(opts["workers"]))
    start = time.perf_counter() - state["seconds"]
    deadline = None if opts["minutes"] is None else time.perf_counter() + 60.0 * float(opts["minutes"])

    def ckpt_state() -> dict:
        return {
            "config_text": text,
            "config_sha": hashlib.sha256(text.encode()).hexdigest(),
            "options": {k: v for k, v in opts.items() if k not in ("minutes", "workers")},
            "seed": job.seed,
            "split": job.split_config(),
            "grid_spec": job.spec.to_dict(),
            "curve": state["curve"],
            "seconds": time.perf_counter() - start,
            "first_pass": state["first_pass"],
        }

    progress = _progress(job.progress, int(opts["generations"]), pop.generation)
    try:
        while pop.generation < int(opts["generations"]) and (
            deadline is None or time.perf_counter() < deadline
        ):
            weights_only = pop.generation < int(opts["weights_first"])
            for k, v in structural.items():
                setattr(gc, k, 0.0 if weights_only else v)
            # steps 1-6: every genome on every training grid (or on this generation's sample of them)
            genomes = list(pop.population.values())
            sel = _sample(job.seed, pop.generation, len(train_idx), int(opts["train_sample"]))
            results = fitness_pool.map([compile_genome(g, gc) for g in genomes], sel)
            for g, (fit, _) in zip(genomes, results, strict=True):
                g.fitness = fit
            best_i = max(range(len(genomes)), key=lambda i: genomes[i].fitness)
            best = genomes[best_i]
            sample_fitness = best.fitness
            if sel is not None:  # the run's best is judged on all training grids
                (full_fit, full_solved), = fitness_pool.map([compile_genome(best, gc)])
                results[best_i] = (full_fit, full_solved)
            best_fitness = results[best_i][0]
            if pop.best_genome is None or best_fitness > pop.best_genome.fitness:
                pop.best_genome = copy.deepcopy(best)
                pop.best_genome.fitness = best_fitness
            # step 7: the generation's best genome on the test grids
            net = compile_genome(best, gc)
            _, solved = grid_rollout(net, encoding, test_idx) if len(test_idx) else (None, np.zeros(1))
            seconds = time.perf_counter() - start
            row = {
                "grids_seen": pop.generation + 1,
                "x_label": "generation",
                "solved_rate": float(solved.mean()),
                "fitness": float(best_fitness),
                "train_solved_rate": results[best_i][1],
                "mean_fitness": float(np.mean([g.fitness for g in genomes])),
                "species": len(pop.species.species),
                "nodes": len(best.nodes),
                "links": sum(c.enabled for c in best.connections.values()),
                "seconds": round(seconds, 3),
            }
            if sel is not None:
                row["sample_fitness"] = float(sample_fitness)
            state["curve"].append(row)
            if state["first_pass"] is None and row["solved_rate"] > THESIS_RESULT:
                state["first_pass"] = {"generation": row["grids_seen"], "seconds": round(seconds, 3)}
            # step 8: the next generation
            pop.population = pop.reproduction.reproduce(config, pop.species, config.pop_size, pop.generation)
            if not pop.species.species:
                pop.population = pop.reproduction.create_new(config.genome_type, gc, config.pop_size)
            pop.species.speciate(config, pop.population, pop.generation)
            pop.generation += 1
            if progress is not None:
                progress.advance(row)
            if pop.generation % int(opts["checkpoint_every"]) == 0:
                save_checkpoint(ckpt_path, pop, ckpt_state())
        if not state["curve"]:
            raise NavtacticError(
                f"nothing to do: the run in {out} already has {pop.generation} generations; "
                f"ask for more with --generations."
            )
        save_checkpoint(ckpt_path, pop, ckpt_state())
    finally:
        fitness_pool.close()
        if progress is not None:
            progress.stop()
    for k, v in structural.items():
        setattr(gc, k, v)
    best = pop.best_genome
    atomic_write_text(out / "neat.cfg", text)
    policy = NeatPolicy(
        job.spec,
        {**genome_io.genome_to_dict(best), "num_inputs": encoding.num_inputs},
        opts["encoding"],
        {k: v for k, v in opts.items() if k not in ("workers",)},
    )
    info = {
        "train_seconds": time.perf_counter() - start,
        "curve": state["curve"],
        "generations": pop.generation,
        "best_fitness": best.fitness,
        "best_nodes": len(best.nodes),
        "best_links": sum(c.enabled for c in best.connections.values()),
        "thesis_result_first_passed": state["first_pass"],
        "encoding": opts["encoding"],
        "resumed": data is not None,
        "checkpoint": CHECKPOINT,
    }
    return policy, info


def _sample(seed: int, generation: int, n: int, size: int) -> np.ndarray | None:
    """Rows of the training grids that generation ``generation`` is judged on (None: all of them).

    Drawn from the run's seed and the generation alone, so a resumed run draws the same samples."""
    if size <= 0 or size >= n:
        return None
    rng = np.random.default_rng([int(seed), int(generation), 0x5A4D])
    return np.sort(rng.choice(n, size=size, replace=False))


class _progress:
    """A rich progress bar over generations (or nothing)."""

    def __new__(cls, enabled: bool, total: int, done: int):
        if not enabled:
            return None
        return super().__new__(cls)

    def __init__(self, enabled: bool, total: int, done: int) -> None:
        from rich.progress import Progress

        self.bar = Progress(transient=True)
        self.bar.start()
        self.task = self.bar.add_task("NEAT generations", total=total, completed=done)

    def advance(self, row: dict) -> None:
        self.bar.update(
            self.task,
            advance=1,
            description=f"gen {row['grids_seen']} fit {row['fitness']:.3f} "
            f"test {100 * row['solved_rate']:.1f}%",
        )

    def stop(self) -> None:
        self.bar.stop()
