"""The batch commands: run scenario files, rebuild a report, compare two result sets."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from navtactic.cli.options import JsonFlag, emit


def run(
    scenarios: Annotated[list[Path], typer.Argument(help="Scenario files (TOML), e.g. scenarios/quickstart.toml.")],
    out: Annotated[
        Path | None,
        typer.Option(
            help="Results folder (default: runs/<scenario name>); rerunning the same command finishes what is missing."
        ),
    ] = None,
    workers: Annotated[int, typer.Option(help="Cells run at once, each in its own process.")] = 1,
    backend: Annotated[str, typer.Option(help="local (a process pool) or ray (Ray tasks).")] = "local",
    ray_address: Annotated[
        str | None, typer.Option(help="ray: an existing cluster (HOST:PORT or auto) instead of a local Ray instance.")
    ] = None,
    only: Annotated[
        list[str] | None,
        typer.Option(help="Run only this experiment of the scenarios (repeat for more), e.g. --only table-4-6."),
    ] = None,
    reuse: Annotated[
        list[Path] | None,
        typer.Option(
            help="Another results folder whose trained policies are "
            "copied where a cell has the same training inputs, "
            "instead of training again (repeat for more)."
        ),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Run every policy of the scenarios on the same seeds: train (or reuse), evaluate, report."""
    from navtactic.batch.runner import run_batch

    r = run_batch(
        list(scenarios),
        out,
        workers=workers,
        backend=backend,
        ray_address=ray_address,
        command=["navtactic", *sys.argv[1:]],
        only=only,
        reuse=reuse,
    )
    text = r["report"].pop("markdown")
    emit(r, as_json, f"{r['cells']} cells ({r['ran']} run now, {r['reused']} already stored) in {r['out']}\n{text}")


def report(
    directory: Annotated[Path, typer.Argument(help="A results folder written by `navtactic run`.")],
    plots: Annotated[bool, typer.Option(help="Also redraw the PNG plots.")] = True,
    partial: Annotated[
        bool,
        typer.Option(
            help="Report the cells committed so far of an unfinished batch (summary.md says how many are left out)."
        ),
    ] = False,
    as_json: JsonFlag = False,
) -> None:
    """Rebuild episodes.csv, summary.csv, summary.md and the plots of a batch from its stored rows (runs nothing)."""
    from navtactic.batch.report import build_report

    r = build_report(directory, plots=plots, partial=partial)
    text = r.pop("markdown")
    emit(r, as_json, text)


def compare(
    a: Annotated[Path, typer.Argument(help="A results folder written by `navtactic run`.")],
    b: Annotated[Path, typer.Argument(help="Another one.")],
    out: Annotated[Path | None, typer.Option(help="Also write the comparison as markdown to this file.")] = None,
    as_json: JsonFlag = False,
) -> None:
    """Two result sets side by side: each figure's difference (B - A) and a significance test on the per-seed
    figures (Welch's t-test; baselines: over episodes)."""
    from navtactic.batch.compare import compare

    r = compare(a, b)
    if out is not None:
        from navtactic.artifacts import atomic_write_text

        atomic_write_text(out, r["markdown"])
    text = r.pop("markdown")
    emit(r, as_json, text)
