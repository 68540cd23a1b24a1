"""Where a batch's cells run: a local pool of spawned processes, Ray tasks, or this process (inline).

A cell runs in a fresh worker process (libsumo allows one simulation per process; learners set process-wide
state): the local pool spawns one per cell, Ray gives each task a fresh worker. ``inline`` runs the cells one
after another in the calling process, for tests and debugging; it is the same cell function.
Every backend calls ``notify(key, "started" | "done" | "failed")`` as cells start and end.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from pathlib import Path

from navtactic.batch.cells import Cell
from navtactic.batch.worker import run_cell
from navtactic.errors import NavtacticError

BACKENDS = ("local", "ray", "inline")

Notify = Callable[[str, str], None]


def run_inline(cells: list[Cell], out: Path, workers: int, notify: Notify, reuse: tuple[str, ...] = ()) -> None:
    """Every cell in this process, one after another (``workers`` is ignored): for tests and debugging. A cell's
    learner sets process-wide state within its own scope, so cells in one process do not influence each other."""
    for cell in cells:
        notify(cell.key, "started")
        try:
            run_cell(cell.to_dict(), str(out), reuse)
        except Exception as exc:
            notify(cell.key, "failed")
            raise _cell_error(cell, exc) from None
        notify(cell.key, "done")


def run_local(cells: list[Cell], out: Path, workers: int, notify: Notify, reuse: tuple[str, ...] = ()) -> None:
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
    notify: Notify,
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


def run_cells(
    backend: str,
    cells: list[Cell],
    out: Path,
    workers: int,
    notify: Notify,
    ray_address: str | None = None,
    reuse: tuple[str, ...] = (),
) -> None:
    """Run ``cells`` into the results folder ``out`` on ``backend`` (one of :data:`BACKENDS`)."""
    if backend == "ray":
        run_ray(cells, out, workers, notify, ray_address, reuse)
    elif backend == "inline":
        run_inline(cells, out, workers, notify, reuse)
    else:
        run_local(cells, out, workers, notify, reuse)
