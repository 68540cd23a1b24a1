"""The navtactic command line: one Typer app assembled from a module per command group (grid, tactical, nav,
batch, bench), its entry point :func:`main`, and the process's signal handling in one place.

The commands are thin: they parse, call the library and print. Library errors (:class:`NavtacticError`)
end in one sentence on stderr and the error's exit code; Ctrl-C ends with 130, SIGTERM with 143.
"""

from __future__ import annotations

import os
import signal
import sys

import typer

from navtactic.cli import batch, bench, grid, learners, nav, tactical
from navtactic.errors import NavtacticError

app = typer.Typer(
    help="Two-level path planning for simulated driving: routing on SUMO networks, "
    "tactical policies on the thesis grid task and highway lanes.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.command("run")(batch.run)
app.command("report")(batch.report)
app.command("compare")(batch.compare)
app.command("learners")(learners.learners)
app.command("route")(nav.route)
app.command("drive")(nav.drive)
app.add_typer(grid.app, name="grid")
app.add_typer(tactical.app, name="tactical")
app.add_typer(bench.app, name="bench")
app.add_typer(nav.networks_app, name="networks")


class Terminated(SystemExit):
    """SIGTERM, raised in the main thread: it passes every ``except Exception`` as Ctrl-C's KeyboardInterrupt
    does, so both take the same way out (the batch runner ends its workers; what is committed stays, and a
    training resumes from its checkpoint), and the process exits with 143."""

    def __init__(self) -> None:
        super().__init__(143)


def _terminated(signum: int, frame: object) -> None:
    raise Terminated()


def _ours() -> bool:
    return signal.getsignal(signal.SIGTERM) is _terminated


def _block_sigterm_for_fork() -> None:
    if _ours():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})


def _unblock_sigterm_in_parent() -> None:
    if _ours():
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


def _default_sigterm_in_child() -> None:
    """A process forked while :func:`main`'s handler is installed (a learner's fork pool) gets the default back:
    SIGTERM kills it at once, which a pool's ``terminate`` (it sends SIGTERM, then waits) relies on. The signal
    is blocked across the fork, so one sent before this reset waits and then kills, instead of reaching the
    inherited handler (which would only unwind the worker) or being lost."""
    if _ours():
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


os.register_at_fork(
    before=_block_sigterm_for_fork, after_in_parent=_unblock_sigterm_in_parent, after_in_child=_default_sigterm_in_child
)


def main() -> None:
    """Entry point: run the app; library errors become one sentence on stderr and their exit code; Ctrl-C
    ends it with 130 (typer's way), SIGTERM with 143."""
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        app(prog_name="navtactic")  # the usage lines name the command, also under python -m navtactic
    except NavtacticError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except Terminated:
        typer.echo("terminated.", err=True)
        raise
    except KeyboardInterrupt:
        typer.echo("interrupted.", err=True)
        sys.exit(130)
    finally:  # main called in-process (the tests) leaves the caller's handler as it was
        signal.signal(signal.SIGTERM, previous)
