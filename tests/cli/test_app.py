"""The assembled app: its command tree, every command's help, and how :func:`navtactic.cli.main` ends a run."""

from __future__ import annotations

import os
import signal

import pytest
import typer

from navtactic.cli import app
from tests.conftest import run_cli

COMMANDS = {
    "run": None,
    "report": None,
    "compare": None,
    "learners": None,
    "route": None,
    "drive": None,
    "grid": {"train", "eval", "info"},
    "tactical": {"train", "eval"},
    "bench": {"grid", "highway", "neat-eval", "routing", "qlearning"},
    "networks": {"list"},
}


def test_the_command_tree():
    root = typer.main.get_command(app)
    assert list(root.commands) == list(COMMANDS)  # the order of navtactic --help
    for name, subcommands in COMMANDS.items():
        assert set(getattr(root.commands[name], "commands", None) or ()) == (subcommands or set()), name


@pytest.mark.parametrize(
    "args",
    [[]]
    + [[name] for name in COMMANDS]
    + [[name, sub] for name, subs in COMMANDS.items() for sub in sorted(subs or ())],
    ids=lambda args: " ".join(args) or "navtactic",
)
def test_help_everywhere(args):
    proc = run_cli(*args, "--help")
    assert proc.returncode == 0 and "Usage" in proc.stdout
    assert f"navtactic {' '.join(args)}".strip() in proc.stdout  # usage names the program, as python -m navtactic


def interrupt_grid_info(monkeypatch, action) -> None:
    """``navtactic grid info`` runs ``action`` where it would enumerate the grids."""

    def world(*args, **kwargs):
        action()

    monkeypatch.setattr("navtactic.grid.world.shared_world", world)


def test_ctrl_c_ends_with_130(monkeypatch):
    def ctrl_c():
        raise KeyboardInterrupt

    interrupt_grid_info(monkeypatch, ctrl_c)
    proc = run_cli("grid", "info")
    assert proc.returncode == 130 and "Traceback" not in proc.stderr


def test_sigterm_ends_with_143_and_main_puts_the_callers_handler_back(monkeypatch):
    def callers(signum, frame):
        raise AssertionError("main's own handler takes SIGTERM while it runs")

    interrupt_grid_info(monkeypatch, lambda: os.kill(os.getpid(), signal.SIGTERM))
    previous = signal.signal(signal.SIGTERM, callers)
    try:
        proc = run_cli("grid", "info")
        assert signal.getsignal(signal.SIGTERM) is callers
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert (proc.returncode, proc.stderr.strip()) == (143, "terminated.")
