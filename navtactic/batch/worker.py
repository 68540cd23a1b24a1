"""One cell of a batch, as a worker process runs it: its policy trained (or reused, or resumed), evaluated, committed.

The worker knows a cell's level only through :mod:`navtactic.level`'s protocol and the registry: the level
trains, loads and evaluates; the worker keeps the results folder's rules (a policy cached under its training
key, trained in a hidden folder and renamed into place when done, cells of one training key taking turns,
the rows committed atomically).
"""

from __future__ import annotations

import fcntl
import os
import shutil
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from navtactic import registry
from navtactic.artifacts import atomic_write_json, package_versions
from navtactic.batch.cells import Cell
from navtactic.batch.store import TRAINED, policy_path, policy_ready, write_cell
from navtactic.errors import CheckpointError, NavtacticError
from navtactic.level import Learner, Level


def learner_of(cell: Cell) -> tuple[Level, Learner]:
    """The cell's level and learner."""
    level = registry.level(cell.level)
    return level, level.learner(cell.algo)


def resolved_training(cell: Cell) -> dict:
    """The learner's whole configuration for the cell's training inputs (:meth:`Level.resolve`), JSON-normalised
    (lists, not tuples), as stored cells read it back."""
    import json

    level, learner = learner_of(cell)
    return json.loads(json.dumps(level.resolve(learner, cell.training()), sort_keys=True, default=str))


def one_process(learner: Learner, train: dict) -> dict:
    """A cell is one process on one core: a learner that evaluates in worker processes (``workers``) does it in
    this one (a pool forked inside a Ray worker, whose threads hold locks, can hang), with the same results."""
    if "workers" in learner.options.model_fields:
        return {**train, "options": {**train["options"], "workers": 1}}
    return train


def train_policy(cell: Cell, out: Path, resume: bool = False) -> None:
    """Train the cell's policy into the folder ``out`` through its level (``resume``: from its checkpoint there)."""
    level, learner = learner_of(cell)
    level.train(learner, one_process(learner, cell.training()), out, resume)


def ensure_policy(cell: Cell, root: Path, reuse: tuple[Path, ...] = ()) -> Path:
    """The cell's trained policy folder: reused when its training inputs match, else copied from the first
    results folder of ``reuse`` that holds a finished training of the same identity, else trained in
    ``policies/.<train key>.training`` and renamed into place when training has ended (so no half policy
    is ever read). A training killed midway leaves that folder with the learner's checkpoint; the next
    run of the cell resumes from it (SB3's off-policy learners and NEAT keep checkpoints). A learner without
    one, or a checkpoint that cannot be resumed (:class:`~navtactic.errors.CheckpointError`), starts afresh and
    says why on stderr; any other error ends the cell. Cells of the same training inputs take turns
    through a lock file, which the system releases when its holder dies. A cell whose learner configuration,
    resolved again before it trains, differs from the one its key was made from (the code or a config file
    changed while the batch ran) is refused, so no policy is stored under another configuration's key."""
    train = cell.training()
    final = policy_path(root, str(cell.train_key))
    if policy_ready(final, train):
        return final
    final.parent.mkdir(parents=True, exist_ok=True)
    with _locked(final.parent / f".{cell.train_key}.lock"):
        if policy_ready(final, train):  # another cell trained it while this one waited
            return final
        if final.exists():  # a folder whose record does not match: not ours to trust
            shutil.rmtree(final)
        for other in reuse:
            source = policy_path(other, str(cell.train_key))
            if policy_ready(source, train):
                copy = final.parent / f".{cell.train_key}.copy"
                shutil.rmtree(copy, ignore_errors=True)
                shutil.copytree(source, copy)
                os.replace(copy, final)
                return final
        if "resolved" in train and resolved_training(cell) != train["resolved"]:
            # the learner would train with defaults other than the ones its key was made from
            raise NavtacticError(
                f"the configuration of {cell.experiment}/{cell.policy} (seed {cell.seed}) changed since this batch "
                f"began (navtactic or a config file it reads was changed); run the same command again."
            )
        work = final.parent / f".{cell.train_key}.training"
        resumed = False
        if work.is_dir() and any(work.iterdir()):
            try:
                train_policy(cell, work, resume=True)
                resumed = True
            except CheckpointError as exc:  # nothing to resume from, or not this learner's checkpoint
                print(
                    f"{cell.experiment}/{cell.label} seed {cell.seed}: {str(exc).rstrip('.')}; training afresh.",
                    file=sys.stderr,
                    flush=True,
                )
        if not resumed:
            shutil.rmtree(work, ignore_errors=True)
            work.mkdir()
            train_policy(cell, work)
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


def evaluate_cell(cell: Cell, policy_dir: Path | None) -> list[dict]:
    """One row per evaluation episode (a grid of the split, a highway episode, a routing query) of the cell's
    policy: the one trained into ``policy_dir``, or the baseline's."""
    level, learner = learner_of(cell)
    policy = sidecar = None
    if policy_dir is not None:
        policy, sidecar = registry.load_policy(policy_dir, learner.level)
    return level.evaluate(learner, cell.seed, cell.train, cell.evaluation, policy, sidecar)


def run_cell(cell_data: dict, out: str, reuse: tuple[str, ...] = ()) -> dict:
    """Train (or reuse) and evaluate one cell; commit its rows. Runs in a worker process (or, inline, in the
    caller's: the process-wide settings it makes, torch's thread count and the warning filters, are put back
    after it)."""
    import warnings

    cell, root = Cell.from_dict(cell_data), Path(out)
    level, learner = learner_of(cell)
    with (
        warnings.catch_warnings(),
        _torch_threads(level.torch == "always" or (level.torch == "training" and cell.train is not None)),
    ):
        warnings.filterwarnings("ignore", category=DeprecationWarning)  # highway-env's "out of date" notices
        started = time.perf_counter()
        trained = cell.train is not None and learner.saves_policy
        policy_dir = ensure_policy(cell, root, tuple(map(Path, reuse))) if trained else None
        done_training = time.perf_counter()
        rows = evaluate_cell(cell, policy_dir)
    seconds = {"train": round(done_training - started, 3), "eval": round(time.perf_counter() - done_training, 3)}
    write_cell(root, cell, rows, seconds)
    return {"key": cell.key, "seconds": seconds}


@contextmanager
def _torch_threads(one: bool) -> Iterator[None]:
    """torch on one thread inside (one cell per core; the learners scope their own settings within it), when
    ``one``; the thread count is put back after."""
    if not one:
        yield
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
