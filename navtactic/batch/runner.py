"""The batch runner: a scenario set expanded into cells, checked, then every cell not yet committed run on a
backend, and the report built from the stored rows.

The results folder's format is :mod:`navtactic.batch.store`'s, one cell's work :mod:`navtactic.batch.worker`'s,
where cells run :mod:`navtactic.batch.backends`'s. Before anything runs, the preflight checks every cell's
environment and learner configuration with the levels' own checks (:mod:`navtactic.level`), so a bad network,
route, split or option is one sentence naming the file and key, and nothing is written.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from navtactic import registry
from navtactic.artifacts import package_versions
from navtactic.batch.backends import BACKENDS, check_ray_address, run_cells
from navtactic.batch.cells import Cell, expand, unique
from navtactic.batch.report import build_report
from navtactic.batch.schema import ScenarioFile, load_scenario
from navtactic.batch.store import cell_path, check_out_dir, check_reuse_dir, machine, read_cell, write_batch
from navtactic.batch.worker import resolved_training
from navtactic.errors import NavtacticError


# -- the scenario set -----------------------------------------------------------------------------
def load_cells(paths: Iterable[str | Path]) -> tuple[dict[str, tuple[Path, ScenarioFile]], list[Cell]]:
    """The scenarios of ``paths`` (validated) and their cells, in order."""
    scenarios: dict[str, tuple[Path, ScenarioFile]] = {}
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


def preflight(scenarios: dict[str, tuple[Path, ScenarioFile]], cells: list[Cell]) -> list[Cell]:
    """Check every cell's environments and learner configuration with its level's own checks, here and before
    anything runs (an error names the file and the key); return the cells with each learner's resolved
    configuration in its training inputs (``train["resolved"]``), which the training key hashes."""
    checked: set[str] = set()
    for cell in cells:
        level = registry.level(cell.level)
        there = cell.evaluation.get("env")  # where a policy trained in another experiment is driven
        for task in (cell.train or cell.evaluation["baseline"], there):
            for environment in [] if task is None else level.environments(task):
                probe = json.dumps([cell.level, environment], sort_keys=True)
                if probe in checked:
                    continue
                checked.add(probe)
                try:
                    level.check_environment(environment)
                except NavtacticError as exc:
                    msg = str(exc).rstrip(".")
                    raise NavtacticError(
                        f"{scenarios[cell.scenario][0]}: key 'experiments.{cell.experiment}.env'"
                        f"{' ' if msg.startswith('(') else ': '}{msg}."
                    ) from None
    resolved: dict[str, dict] = {}
    out = []
    for cell in cells:
        if cell.train is None:
            out.append(cell)
            continue
        probe = json.dumps([cell.level, cell.train], sort_keys=True)
        try:
            if probe not in resolved:
                resolved[probe] = resolved_training(cell)
        except NavtacticError as exc:
            raise NavtacticError(
                f"{scenarios[cell.scenario][0]}: key 'experiments.{cell.experiment}.policies."
                f"{cell.policy}' ({cell.label}): {str(exc).rstrip('.')}."
            ) from None
        out.append(replace(cell, train={**cell.train, "resolved": resolved[probe]}))
    return out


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
    paths: Sequence[str | Path],
    out: str | Path | None = None,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    command: list[str] | None = None,
    progress: bool | None = None,
    only: list[str] | None = None,
    reuse: Sequence[str | Path] | None = None,
) -> dict:
    """Run the scenarios of ``paths`` into ``out`` (default ``runs/<name>``, or ``runs/<name>@<experiments>``
    with ``only``): every cell not yet committed (of the experiments ``only`` names, if it names any), then
    the report; return ``{"out", "cells", "ran", "reused", "report"}``. A policy that one of the results
    folders ``reuse`` (or a scenario's own ``reuse``) holds under the cell's training key (the same training
    inputs) is copied, not trained again."""
    if workers < 1:
        raise NavtacticError(f"--workers must be at least 1, not {workers}.")
    if backend not in BACKENDS:
        raise NavtacticError(f"--backend must be one of {', '.join(BACKENDS)}, not {backend!r}.")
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
    named = [(Path(r), "--reuse") for r in reuse or ()]
    named += [(p.parent / r, f"{p}: reuse") for p, s in scenarios.values() for r in s.reuse]  # relative to the file
    sources = tuple(dict.fromkeys(str(check_reuse_dir(path, out, what)) for path, what in named))
    all_cells = preflight(scenarios, all_cells)
    if backend == "ray" and ray_address is not None:
        check_ray_address(ray_address)
    cells = unique(all_cells)
    record: dict[str, Any] = {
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
    write_batch(out, record)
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
            run_cells(backend, missing, out, workers, bar, ray_address, sources)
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


__all__ = ["run_batch", "load_cells", "preflight"]
