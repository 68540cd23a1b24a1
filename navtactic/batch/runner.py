"""The batch runner: cells trained (or reused) and evaluated in worker processes, committed one by one, resumable.

Layout of an output folder::

    DIR/batch.json            the scenarios it holds (a folder holds one set of scenarios), their cells, the command
    DIR/policies/<train key>/ a trained policy (its own folder and sidecar, plus batch-train.json: the inputs)
    DIR/cells/<cell key>.json one cell's evaluation rows with a checksum, written atomically
    DIR/episodes.csv          every row of every cell of the scenarios, in cell order
    DIR/summary.csv, summary.md, *.png   the report (navtactic.batch.report)

A cell runs in a fresh worker process (libsumo allows one simulation per process; learners set
process-wide state): a local pool of spawned processes, or Ray tasks. A cell's file is written
only when it is complete, so after a crash (even ``kill -9``) rerunning the same command finishes
only what is missing; a file that does not parse or whose checksum fails is redone, never read.
"""

from __future__ import annotations

import fcntl
import functools
import hashlib
import json
import os
import platform
import shutil
import socket
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

from navtactic.artifacts import atomic_write_json, atomic_write_text, package_versions
from navtactic.batch.cells import Cell, expand, training_identity, unique
from navtactic.batch.schema import Scenario, load_scenario
from navtactic.errors import NavtacticError

FORMAT = 1
BATCH = "batch.json"
TRAINED = "batch-train.json"


# -- the scenario set and its folder --------------------------------------------------------------
def load_cells(paths: Iterable[str | Path]) -> tuple[dict[str, tuple[Path, Scenario]], list[Cell]]:
    """The scenarios of ``paths`` (validated) and their cells, in order."""
    scenarios: dict[str, tuple[Path, Scenario]] = {}
    cells: list[Cell] = []
    for path in paths:
        s = load_scenario(path)
        if s.name in scenarios:
            raise NavtacticError(f"{path}: key 'name' repeats the scenario name {s.name!r} of {scenarios[s.name][0]}.")
        scenarios[s.name] = (Path(path), s)
        cells.extend(expand(s))
    if not scenarios:
        raise NavtacticError("name at least one scenario file.")
    return scenarios, cells


def preflight(scenarios: dict[str, tuple[Path, Scenario]], cells: list[Cell]) -> list[Cell]:
    """Check every cell's learner options, environment and route with the library's own checks, here and
    before anything runs (an error names the file and the policy's key); return the cells with each
    learner's resolved configuration in its training inputs (``train["resolved"]``), which the training
    key hashes."""
    routes: set[str] = set()
    for cell in cells:
        task = cell.train or cell.evaluation["baseline"]
        if task["level"] == "navigation":
            probe = json.dumps([task[k] for k in ("net", "from", "to", "closures", "vclass")])
            if probe not in routes:
                routes.add(probe)
                try:
                    _navigation_setup(task)
                except NavtacticError as exc:
                    raise NavtacticError(
                        f"{scenarios[cell.scenario][0]}: key 'experiments.{cell.experiment}.env' "
                        f"(net {task['net']}): {str(exc).rstrip('.')}."
                    ) from None
            continue
        there = cell.evaluation.get("env")  # where a policy trained in another experiment is driven
        for route in (
            task.get("overrides", {}).get("route") if task["level"] == "highway" else None,
            there["overrides"].get("route") if there else None,
        ):
            if route is None or json.dumps(route, sort_keys=True) in routes:
                continue
            routes.add(json.dumps(route, sort_keys=True))
            from navtactic.highway.scenarios import corridor_segments

            try:
                corridor_segments(route)
            except NavtacticError as exc:
                raise NavtacticError(
                    f"{scenarios[cell.scenario][0]}: key 'experiments.{cell.experiment}.env' "
                    f"(net {route['net']}, from {route['from']}, to {route['to']}): "
                    f"{str(exc).rstrip('.')}."
                ) from None
    resolved: dict[str, dict | None] = {}
    checked: set[str] = set()
    out = []
    for cell in cells:
        probe = json.dumps([cell.train, cell.evaluation.get("baseline")], sort_keys=True)
        there = cell.evaluation.get("env")
        try:
            if probe not in resolved:
                resolved[probe] = check_cell(cell)
            if there is not None and json.dumps(there, sort_keys=True) not in checked:
                from navtactic.highway.scenarios import resolved_config

                resolved_config(there["scenario"], there["overrides"])
                checked.add(json.dumps(there, sort_keys=True))
        except NavtacticError as exc:
            raise NavtacticError(
                f"{scenarios[cell.scenario][0]}: key 'experiments.{cell.experiment}.policies."
                f"{cell.policy}' ({cell.label}): {str(exc).rstrip('.')}."
            ) from None
        out.append(cell if cell.train is None else replace(cell, train={**cell.train, "resolved": resolved[probe]}))
    return out


def check_cell(cell: Cell) -> dict | None:
    """The learner's own option checks (nothing is trained), or the environment's for a baseline; for a
    trained policy return its resolved configuration (:func:`resolved_training`)."""
    t = cell.train
    if t is None:
        base = cell.evaluation["baseline"]
        if base["level"] == "highway":
            from navtactic.highway.scenarios import resolved_config

            resolved_config(base["scenario"], base["overrides"])
        elif base["level"] == "grid":
            _grid_split_check(base["spec"], base["split"])
        return None  # navigation: the network, edges and closures are checked by preflight
    return resolved_training(t)


def resolved_training(t: dict) -> dict:
    """The learner's whole configuration for training inputs ``t``, checked: its defaults under the given
    options, the NEAT config file's text, the highway-env config it trains on. It goes into the training key,
    so a changed default retrains a cached policy as a changed option does. JSON-normalised (lists, not
    tuples), as stored cells read it back."""
    if t["level"] == "navigation":  # qlearning's options are checked by the schema
        import inspect

        from navtactic.nav.qlearning import QRouter

        params = inspect.signature(QRouter).parameters
        defaults = {k: p.default for k, p in params.items() if p.default is not inspect.Parameter.empty}
        resolved: dict = {"options": {**defaults, **t["options"], "metric": t["metric"], "seed": t["seed"]}}
    elif t["level"] == "grid":
        _grid_split_check(t["spec"], t["split"])
        if t["algo"].startswith("dqn"):
            from navtactic.grid.dqn import FAST_DEFAULTS, THESIS_DEFAULTS, _config

            defaults = THESIS_DEFAULTS if t["algo"] == "dqn-thesis" else FAST_DEFAULTS
            resolved = {"options": _config(defaults, t["options"], t["algo"])}
        else:
            from navtactic.grid.neat import ALGOS, grid_config_path, resolve_options

            opts = resolve_options(t["algo"], t["options"])
            shipped = grid_config_path(ALGOS[t["algo"]]["shipped_config"])
            resolved = {"options": opts, "neat_config": _config_text(opts["neat_config"] or shipped)}
    else:
        from navtactic.highway.scenarios import resolved_config
        from navtactic.highway.train import check_budget, resolve_algo

        job = _highway_job(t, Path("."))
        check_budget(job, ("budget", "options.minutes"))
        if t["algo"] == "neat":
            from navtactic.highway.neat import resolve_options as neat_options
            from navtactic.learn.neat.config import shipped_config_path

            opts = neat_options(job)
            shipped = shipped_config_path("navtactic.highway", "neat.cfg")
            resolved = {
                "options": opts,
                "neat_config": _config_text(opts["neat_config"] or shipped),
                "env": resolved_config(t["scenario"], t["overrides"]),
            }
        else:
            algo, hyper, overrides = resolve_algo(job)
            resolved = {
                "sb3": algo.sb3,
                "hyper": hyper,
                "steps": t["steps"] or algo.steps,
                "env": resolved_config(t["scenario"], overrides),
            }
            if job.minutes is not None:  # only then: step-budgeted policies keep their keys
                resolved["minutes"] = job.minutes
    return json.loads(json.dumps(resolved, sort_keys=True, default=str))


def _config_text(path) -> str:
    """A NEAT config file's text, read before anything trains (one sentence if it cannot be read)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        raise NavtacticError(f"NEAT config {path} cannot be read.") from None


def _grid_split_check(spec: dict, split: dict) -> None:
    total = _grid_count(tuple(sorted(spec.items())))
    if split["train_grids"] + split["test_grids"] > total:
        raise NavtacticError(
            f"a split of {split['train_grids']:,} + {split['test_grids']:,} grids is larger than "
            f"the {total:,} grids of this task"
        )


@functools.lru_cache(maxsize=16)
def _grid_count(spec: tuple) -> int:
    from navtactic.grid.world import GridSpec, GridWorld

    s = dict(spec)
    return len(
        GridWorld(
            GridSpec(
                height=s["grid_size"],
                width=s["grid_size"],
                walls=s["walls"],
                minus=s["minus"],
                plus=s["plus"],
                reward=s["reward"],
            )
        )
    )


def machine() -> dict:
    """What ran the batch: platform, processor and CPU count (no host name)."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "machine": platform.machine(), "cpu": cpu, "cpus": os.cpu_count()}


def check_out_dir(out: Path, names: list[str], only: list[str] | None = None) -> dict | None:
    """The folder's batch.json when it holds these scenarios, narrowed to the same experiments (None: a new
    or empty folder); any other folder is refused before anything is written."""
    if out.exists() and not out.is_dir():
        raise NavtacticError(f"output path {out} exists and is not a folder.")
    if not out.is_dir() or not any(out.iterdir()):
        return None
    path = out / BATCH
    if not path.is_file():
        raise NavtacticError(f"output folder {out} is not empty and holds no batch run; choose another --out.")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        held = sorted(data["scenarios"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError):
        raise NavtacticError(f"{path} is not a batch record of navtactic; choose another --out.") from None
    if held != sorted(names):
        raise NavtacticError(
            f"output folder {out} holds the results of scenario(s) {', '.join(held)}, not "
            f"{', '.join(sorted(names))}; choose another --out."
        )
    if data.get("only") != (sorted(only) if only else None):
        was = ", ".join(data["only"]) if data.get("only") else "every experiment"
        raise NavtacticError(
            f"output folder {out} holds {was} of {', '.join(held)}, not "
            f"{', '.join(sorted(only)) if only else 'every experiment'}; choose another --out."
        )
    return data


def check_reuse_dir(path: Path, out: Path) -> Path:
    """A results folder to copy trained policies from (``--reuse``), resolved; anything else is refused."""
    if not (path / BATCH).is_file():
        raise NavtacticError(f"--reuse {path} is not a results folder of navtactic run (it holds no {BATCH}).")
    if path.resolve() == out.resolve():
        raise NavtacticError(f"--reuse {path} is the output folder itself.")
    return path.resolve()


# -- cell files -----------------------------------------------------------------------------------
def _checksum(cell: dict, rows: list) -> str:
    text = json.dumps({"cell": cell, "rows": rows}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def cell_path(out: Path, key: str) -> Path:
    return out / "cells" / f"{key}.json"


def read_cell(out: Path, key: str) -> dict | None:
    """A committed cell file (``{"cell", "rows", ...}``), or None when it is missing, partial or corrupt."""
    path = cell_path(out, key)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if (
            data.get("format") != FORMAT
            or data["cell"]["key"] != key
            or data["sha256"] != _checksum(data["cell"], data["rows"])
        ):
            return None
        return data
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, AttributeError):
        return None


def write_cell(out: Path, cell: Cell, rows: list[dict], seconds: dict) -> Path:
    c = cell.to_dict()
    return atomic_write_json(
        cell_path(out, cell.key),
        {"format": FORMAT, "cell": c, "rows": rows, "seconds": seconds, "sha256": _checksum(c, rows)},
    )


# -- one cell (runs in a worker process) ----------------------------------------------------------
def run_cell(cell_data: dict, out: str, reuse: tuple[str, ...] = ()) -> dict:
    """Train (or reuse) and evaluate one cell; commit its rows. Runs in a worker process."""
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)  # highway-env's "out of date" notices
    cell, root = Cell.from_dict(cell_data), Path(out)
    if cell.train is not None and cell.level != "navigation" or cell.level in ("highway", "corridor"):
        import torch

        torch.set_num_threads(1)  # one cell per core; the learners scope their own settings within it
    started = time.perf_counter()
    # navigation: the Q router trains for its targets in the query itself (no Q table is saved)
    policy_dir = (
        None if cell.train is None or cell.level == "navigation" else ensure_policy(cell, root, tuple(map(Path, reuse)))
    )
    trained = time.perf_counter()
    rows = evaluate_cell(cell, policy_dir)
    seconds = {"train": round(trained - started, 3), "eval": round(time.perf_counter() - trained, 3)}
    write_cell(root, cell, rows, seconds)
    return {"key": cell.key, "seconds": seconds}


def policy_ready(directory: Path, train: dict) -> bool:
    """Whether ``directory`` holds a finished training of the same identity as ``train``."""
    try:
        stored = json.loads((directory / TRAINED).read_text(encoding="utf-8")).get("train")
        return isinstance(stored, dict) and training_identity(stored) == training_identity(train)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, AttributeError):
        return False


def ensure_policy(cell: Cell, root: Path, reuse: tuple[Path, ...] = ()) -> Path:
    """The cell's trained policy folder: reused when its training inputs match, else copied from the first
    results folder of ``reuse`` that holds a finished training of the same identity, else trained in
    ``policies/.<train key>.training`` and renamed into place when training has ended (so no half policy
    is ever read). A training killed midway leaves that folder with the learner's checkpoint; the next
    run of the cell resumes from it (SB3's off-policy learners and NEAT keep checkpoints; the others,
    or a checkpoint that cannot be resumed, start afresh). Cells of the same training inputs take turns
    through a lock file, which the system releases when its holder dies. A cell whose learner configuration,
    resolved again before it trains, differs from the one its key was made from (the code or a config file
    changed while the batch ran) is refused, so no policy is stored under another configuration's key."""
    final = root / "policies" / str(cell.train_key)
    if policy_ready(final, cell.train):
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    with _locked(final.parent / f".{cell.train_key}.lock"):
        if policy_ready(final, cell.train):  # another cell trained it while this one waited
            return final
        if final.exists():  # a folder whose record does not match: not ours to trust
            shutil.rmtree(final)
        for other in reuse:
            source = other / "policies" / str(cell.train_key)
            if policy_ready(source, cell.train):
                copy = final.parent / f".{cell.train_key}.copy"
                shutil.rmtree(copy, ignore_errors=True)
                shutil.copytree(source, copy)
                os.replace(copy, final)
                return final
        if "resolved" in cell.train and resolved_training(cell.train) != cell.train["resolved"]:
            # the learner would train with defaults other than the ones its key was made from
            raise NavtacticError(
                f"the configuration of {cell.experiment}/{cell.policy} (seed {cell.seed}) changed since this batch "
                f"began (navtactic or a config file it reads was changed); run the same command again."
            )
        work = final.parent / f".{cell.train_key}.training"
        resumed = False
        if work.is_dir() and any(work.iterdir()):
            try:
                train_policy(cell.train, work, resume=True)
                resumed = True
            except NavtacticError:  # nothing to resume from, or not this learner's checkpoint
                pass
        if not resumed:
            shutil.rmtree(work, ignore_errors=True)
            work.mkdir()
            train_policy(cell.train, work)
        atomic_write_json(
            work / TRAINED, {"train": cell.train, "train_key": cell.train_key, "versions": package_versions()}
        )
        os.replace(work, final)
    return final


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on the file ``path`` (made if missing), and remove the file before letting go,
    so no lock file stays behind. A waiter whose file was removed meanwhile takes the lock again on the file
    now at ``path``; the system releases the lock of a holder that dies, whose file the next holder removes."""
    while True:
        f = open(path, "a+b")  # noqa: SIM115 - held across the yield
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            current = os.fstat(f.fileno()).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            current = False
        if current:
            break
        f.close()
    try:
        yield
    finally:
        path.unlink(missing_ok=True)
        f.close()


def train_policy(t: dict, out: Path, resume: bool = False) -> None:
    """Train the policy of training inputs ``t`` into the empty folder ``out`` with the library's trainers
    (``resume``: go on from the learner's checkpoint in ``out``; a learner without one raises NavtacticError).
    A cell is one process on one core: NEAT evaluates its genomes in that process (``workers`` 1; a pool
    forked inside a Ray worker, whose threads hold locks, can hang), with the same fitness as in parallel."""
    if "neat" in t["algo"]:
        t = {**t, "options": {**t["options"], "workers": 1}}
    if t["level"] == "grid":
        from navtactic.grid.job import GridTrainJob, fit_grid_policy
        from navtactic.grid.world import GridSpec

        s = t["spec"]
        spec = GridSpec(
            height=s["grid_size"],
            width=s["grid_size"],
            walls=s["walls"],
            minus=s["minus"],
            plus=s["plus"],
            reward=s["reward"],
        )
        if resume and not (out / "checkpoint.json").is_file():
            raise NavtacticError(f"{out} holds no checkpoint of {t['algo']}.")
        fit_grid_policy(
            GridTrainJob(
                algo=t["algo"],
                seed=t["seed"],
                out=out,
                spec=spec,
                options=dict(t["options"]),
                progress=False,
                resume=resume,
                **t["split"],
            )
        )
        return
    from navtactic.highway.train import train

    job = _highway_job(t, out, resume)
    if t["algo"] == "neat":
        from navtactic.highway.neat import train_neat

        train_neat(job)
    else:
        train(job)


def _highway_job(t: dict, out: Path, resume: bool = False):
    """The highway trainer's job for training inputs ``t`` (a preflight check passes ``out`` unused). The option
    ``minutes`` is the trainer's wall-time budget (as ``--minutes``), not a learner option; the preflight's
    ``check_budget`` refuses one that is not a positive number."""
    from navtactic.highway.train import HighwayTrainJob

    options = dict(t["options"])
    minutes = options.pop("minutes", None)
    return HighwayTrainJob(
        algo=t["algo"],
        env=t["scenario"],
        seed=t["seed"],
        out=out,
        steps=t["steps"],
        minutes=minutes,
        options=options,
        overrides=dict(t["overrides"]),
        simulator=t["simulator"],
        progress=False,
        resume=resume,
    )


def evaluate_cell(cell: Cell, policy_dir: Path | None) -> list[dict]:
    """One row per evaluation episode (a grid of the split; a highway episode) of the cell's policy."""
    if cell.level == "grid":
        return _evaluate_grid(cell, policy_dir)
    if cell.level == "navigation":
        return _evaluate_navigation(cell)
    return _evaluate_highway(cell, policy_dir)


def _navigation_setup(task: dict):
    """The compiled network and the closures of a navigation task; unknown networks, edges or closures refused."""
    from navtactic.nav.graph import load_graph
    from navtactic.nav.router import Closures

    graph = load_graph(task["net"], task["vclass"])
    graph.edge(task["from"], "start edge")
    graph.edge(task["to"], "target edge")
    return graph, Closures.parse(task["closures"], graph)


def _navigation_queries(graph, router, closures, first: tuple[str, str], extra: int, seed: int) -> list:
    """The experiment's query, then ``extra`` random (start, target) pairs that A* can route, drawn with ``seed``."""
    import numpy as np

    from navtactic.errors import NoRouteError

    queries = [first]
    rng = np.random.default_rng(seed)
    usable = np.flatnonzero(graph.usable)
    for _ in range(50 * extra):
        if len(queries) > extra:
            break
        s, t = (graph.edge_ids[i] for i in rng.choice(usable, size=2, replace=False))
        try:
            router.route(s, t, "astar", closures)
        except NoRouteError:
            continue
        queries.append((s, t))
    return queries


def _evaluate_navigation(cell: Cell) -> list[dict]:
    """One row per routing query: found, cost, A*'s optimal cost beside it, the ratio, nodes settled."""
    from navtactic.errors import NoRouteError
    from navtactic.nav.router import Router

    task = cell.train or cell.evaluation["baseline"]
    graph, closures = _navigation_setup(task)
    exact = Router(graph, task["metric"])
    e = cell.evaluation
    queries = _navigation_queries(graph, exact, closures, (task["from"], task["to"]), e["random_queries"], e["seed"])
    if cell.algo == "qlearning":
        from navtactic.nav.qlearning import QRouter

        q = QRouter(graph, task["metric"], seed=cell.seed, **task["options"])

        def plan(s: str, t: str):
            return q.route(s, t, closures)
    else:

        def plan(s: str, t: str):
            return exact.route(s, t, cell.algo, closures)

    rows = []
    for i, (s, t) in enumerate(queries):
        try:
            optimal = exact.route(s, t, "astar", closures).cost
        except NoRouteError:
            optimal = None
        try:
            r = plan(s, t)
            found, cost, edges, settled = True, float(r.cost), len(r.edges), int(r.settled)
        except NoRouteError:
            found, cost, edges, settled = False, None, None, None
        ratio = None if cost is None or not optimal else cost / optimal
        rows.append(
            {
                "episode": i,
                "from": s,
                "to": t,
                "found": found,
                "cost": cost,
                "optimal_cost": optimal,
                "cost_ratio": ratio,
                "optimal": None if ratio is None else bool(ratio <= 1 + 1e-9),
                "edges": edges,
                "settled": settled,
            }
        )
    return rows


def _evaluate_grid(cell: Cell, policy_dir: Path | None) -> list[dict]:
    import numpy as np

    from navtactic.grid.job import grid_sets
    from navtactic.grid.metrics import rollout
    from navtactic.grid.world import GridSpec, GridWorld

    source = cell.train or cell.evaluation["baseline"]
    s = source["spec"]
    world = GridWorld(
        GridSpec(
            height=s["grid_size"],
            width=s["grid_size"],
            walls=s["walls"],
            minus=s["minus"],
            plus=s["plus"],
            reward=s["reward"],
        )
    )
    e = cell.evaluation
    grids = grid_sets(world, source["split"], e["split"])
    if e["episodes"] is not None and e["episodes"] < len(grids):
        grids = np.sort(np.random.default_rng(e["seed"]).choice(grids, size=e["episodes"], replace=False))
    optimal = world.optimal_steps()[grids]
    if policy_dir is None:  # the A* oracle: every grid solved in A*'s steps
        solved, steps = np.ones(len(grids), dtype=bool), optimal.copy()
    else:
        from navtactic.learn.policy import load_policy

        policy, _ = load_policy(policy_dir, level="grid")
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


def _evaluate_highway(cell: Cell, policy_dir: Path | None) -> list[dict]:
    from navtactic.highway.evaluation import evaluate, task_policy

    e = cell.evaluation
    if policy_dir is None:
        from navtactic.highway.drivers import driver

        base = e["baseline"]
        policy, env, overrides, simulator = driver(base["algo"]), base["scenario"], base["overrides"], base["simulator"]
    elif "env" in e:  # trained in another experiment: this one's road, traffic and simulator, the policy's
        # own action, observation and decision frequency
        from navtactic.highway.evaluation import INTERFACE

        _, policy, _, trained = task_policy(policy_dir, None, None)
        env, simulator = e["env"]["scenario"], e["env"]["simulator"]
        overrides = {**e["env"]["overrides"], **{k: v for k, v in trained.items() if k in INTERFACE}}
    else:
        _, policy, env, overrides = task_policy(policy_dir, None, None)
        simulator = cell.train["simulator"]
    rows, _ = evaluate(env, policy, episodes=e["episodes"], seed=e["seed"], overrides=overrides, simulator=simulator)
    return [{"episode": i, **r.to_dict()} for i, r in enumerate(rows)]


# -- backends -------------------------------------------------------------------------------------
def run_local(
    cells: list[Cell], out: Path, workers: int, notify: Callable[[str, str], None], reuse: tuple[str, ...] = ()
) -> None:
    """Every cell in its own spawned process, ``workers`` at a time; ``notify(key, "started"|"done")``."""
    ctx = get_context("spawn")
    failure: BaseException | None = None
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, max_tasks_per_child=1, initializer=_watch_parent, initargs=(os.getpid(),)
    ) as pool:
        try:
            pending = {pool.submit(run_cell, c.to_dict(), str(out), reuse): c for c in cells}
            for c in cells[:workers]:
                notify(c.key, "started")
            queue = list(cells[workers:])
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    cell = pending.pop(fut)
                    exc = fut.exception()
                    if exc is not None and failure is None:
                        failure = _cell_error(cell, exc)
                        for f in pending:
                            f.cancel()
                        queue.clear()
                    notify(cell.key, "done" if exc is None else "failed")
                    if queue:
                        notify(queue.pop(0).key, "started")
                pending = {f: c for f, c in pending.items() if not f.cancelled()}
        except BaseException:  # Ctrl-C or SIGTERM (see navtactic.cli.main): no worker trains on unwatched
            _end_workers(pool)
            raise
    if failure is not None:
        raise failure


def _watch_parent(parent: int, every: float = 0.5) -> None:
    """Pool initializer: end this worker as soon as the batch process that started it is gone (killed with
    ``kill -9``, say), so no orphan goes on training beside the rerun that resumes its cell."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="navtactic-parent-watch", daemon=True).start()


def _end_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's worker processes now and drop its queued cells (their files stay as they are:
    a cell's rows are committed atomically and a training resumes from its checkpoint)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python 3.14
    if terminate is not None:
        terminate()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _cell_error(cell: Cell, exc: BaseException) -> NavtacticError:
    first = (str(exc).strip().splitlines() or [""])[0].rstrip(".")
    what = first if isinstance(exc, NavtacticError) else f"{type(exc).__name__}: {first}"
    seed = "" if cell.seed is None else f", seed {cell.seed}"
    return NavtacticError(
        f"cell {cell.label}{seed} of {cell.scenario}/{cell.experiment} failed ({what}); the "
        f"cells that finished are kept."
    )


def check_ray_address(address: str, timeout: float = 5.0) -> None:
    """Refuse a Ray address whose host and port do not answer (ray.init would wait long for it)."""
    if address == "auto":  # Ray finds the cluster of this machine itself
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not port.isdigit():
        raise NavtacticError(f"--ray-address {address!r} is not HOST:PORT, ray://HOST:PORT or auto.")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout):
            pass
    except OSError:
        raise NavtacticError(f"the Ray address {address} does not answer.") from None


def run_ray(
    cells: list[Cell],
    out: Path,
    workers: int,
    notify: Callable[[str, str], None],
    address: str | None = None,
    reuse: tuple[str, ...] = (),
) -> None:
    """Every cell as a Ray task (one CPU, a fresh worker process per task) on a local Ray instance of
    ``workers`` CPUs, or on the cluster at ``address``; the same cell function as the local backend."""
    try:
        import ray
    except ImportError:
        raise NavtacticError("--backend ray needs the ray package (pip install ray).") from None
    if address is not None:
        check_ray_address(address)
    try:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise NavtacticError(f"Ray could not start or connect ({str(exc).splitlines()[0].rstrip('.')}).") from None
    try:
        task = ray.remote(num_cpus=1, max_calls=1)(run_cell)
        refs = {task.remote(c.to_dict(), str(out.resolve()), reuse): c for c in cells}
        for c in cells[:workers]:
            notify(c.key, "started")
        queue = list(cells[workers:])
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            cell = refs.pop(ready[0])
            try:
                ray.get(ready[0])
            except Exception as exc:  # a task's error, re-raised by Ray
                for ref in refs:
                    ray.cancel(ref)
                cause = getattr(exc, "cause", None) or exc
                raise _cell_error(cell, cause) from None
            notify(cell.key, "done")
            if queue:
                notify(queue.pop(0).key, "started")
    finally:
        ray.shutdown()


# -- progress ---------------------------------------------------------------------------------------
class BatchProgress:
    """One display for the batch: cells done, running and left, elapsed and estimated time left."""

    def __init__(self, total: int, done: int, enabled: bool, labels: dict[str, str]) -> None:
        self.total, self.done, self.running, self.labels = total, done, 0, labels
        self.start = time.perf_counter()
        self.finished_now = 0
        self.live = None
        self.enabled = enabled
        if enabled:
            from rich.console import Console
            from rich.live import Live

            self.live = Live(self, console=Console(stderr=True), refresh_per_second=2, transient=False)
            self.live.start()

    def _text(self) -> str:
        elapsed = time.perf_counter() - self.start
        left = self.total - self.done
        eta = "—" if not self.finished_now else _clock(elapsed / self.finished_now * left)
        return (
            f"cells {self.done}/{self.total} done, {self.running} running, {left} left; "
            f"elapsed {_clock(elapsed)}, estimated {eta} left"
        )

    def __rich__(self):
        """What the live display draws at each refresh (so the clock moves between events)."""
        return self._render()

    def _render(self):
        from rich.progress_bar import ProgressBar
        from rich.table import Table

        t = Table.grid(padding=(0, 1))
        t.add_row(ProgressBar(total=max(self.total, 1), completed=self.done, width=30), self._text())
        return t

    def __call__(self, key: str, event: str) -> None:
        if event == "started":
            self.running += 1
        else:
            self.running = max(0, self.running - 1)
            if event == "done":
                self.done += 1
                self.finished_now += 1
            if not self.enabled:
                print(f"{event}: {self.labels.get(key, key)}; {self._text()}", flush=True)
        if self.live is not None:
            self.live.refresh()

    def close(self) -> None:
        if self.live is not None:
            self.live.refresh()
            self.live.stop()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


# -- the batch ------------------------------------------------------------------------------------
def run_batch(
    paths: list[str | Path],
    out: str | Path | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    command: list[str] | None = None,
    progress: bool | None = None,
    only: list[str] | None = None,
    reuse: list[str | Path] | None = None,
) -> dict:
    """Run the scenarios of ``paths`` into ``out`` (default ``runs/<name>``, or ``runs/<name>@<experiments>``
    with ``only``): every cell not yet committed (of the experiments ``only`` names, if it names any), then
    the report; return ``{"out", "cells", "ran", "reused", "report"}``. A policy that one of the results
    folders ``reuse`` holds under the cell's training key (the same training inputs) is copied, not
    trained again."""
    from navtactic.batch.report import build_report

    if workers < 1:
        raise NavtacticError(f"--workers must be at least 1, not {workers}.")
    if backend not in ("local", "ray"):
        raise NavtacticError(f"--backend must be local or ray, not {backend!r}.")
    if ray_address is not None and backend != "ray":
        raise NavtacticError("--ray-address needs --backend ray.")
    scenarios, all_cells = load_cells(paths)
    names = sorted(scenarios)
    if only:
        known = {c.experiment for c in all_cells}
        unknown = sorted(set(only) - known)
        if unknown:
            raise NavtacticError(
                f"--only names experiment(s) {', '.join(unknown)}, which the scenarios do not "
                f"hold; they hold {', '.join(sorted(known))}."
            )
        all_cells = [c for c in all_cells if c.experiment in only]
    default = "+".join(names) + ("@" + "+".join(sorted(set(only))) if only else "")
    out = Path(out) if out is not None else Path("runs") / default
    previous = check_out_dir(out, names, sorted(set(only)) if only else None)
    sources = tuple(str(check_reuse_dir(Path(r), out)) for r in reuse or ())
    all_cells = preflight(scenarios, all_cells)
    if backend == "ray" and ray_address is not None:
        check_ray_address(ray_address)
    cells = unique(all_cells)
    record = {
        "format": FORMAT,
        "scenarios": {
            n: {"file": str(p), "scenario": s.model_dump(mode="json", by_alias=True)} for n, (p, s) in scenarios.items()
        },
        "cells": [c.to_dict() for c in all_cells],
        "command": command or ["navtactic", "run", *map(str, paths)],
        "versions": package_versions(),
        "machine": machine(),
        "backend": backend,
        "only": sorted(set(only)) if only else None,
    }
    if previous is not None:
        record["runs"] = previous.get("runs", 0)
    record["runs"] = record.get("runs", 0) + 1
    (out / "cells").mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / BATCH, record)
    # policies/.<key>.training folders a kill left stay: ensure_policy resumes from their checkpoints
    missing = [c for c in cells if read_cell(out, c.key) is None]
    for c in missing:  # a corrupt file is redone, never read
        cell_path(out, c.key).unlink(missing_ok=True)
    labels = {
        c.key: f"{c.scenario}/{c.experiment} {c.label}" + ("" if c.seed is None else f" seed {c.seed}") for c in cells
    }
    bar = BatchProgress(
        len(cells), len(cells) - len(missing), sys.stderr.isatty() if progress is None else progress, labels
    )
    try:
        if missing:
            if backend == "ray":
                run_ray(missing, out, workers, bar, ray_address, sources)
            else:
                run_local(missing, out, workers, bar, sources)
    finally:
        bar.close()
    report = build_report(out)
    return {
        "out": str(out),
        "cells": len(cells),
        "ran": len(missing),
        "reused": len(cells) - len(missing),
        "report": report,
    }


def read_batch(out: str | Path) -> dict:
    """The batch record of a results folder (written by :func:`run_batch`)."""
    out = Path(out)
    path = out / BATCH
    if not path.is_file():
        raise NavtacticError(f"{out} holds no batch run ({BATCH} is missing).")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError):
        data = None
    if (
        not isinstance(data, dict)
        or not isinstance(data.get("cells"), list)
        or not isinstance(data.get("scenarios"), dict)
    ):
        raise NavtacticError(f"{path} is not a batch record of navtactic.")
    return data


__all__ = ["run_batch", "read_batch", "read_cell", "run_cell", "load_cells", "atomic_write_text"]
