"""Shared fixtures: one enumerated thesis world per test session, and a CLI runner (in this process or a fresh one)."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import traceback
from pathlib import Path

import pytest

from navtactic.grid.world import GridWorld, shared_world


@pytest.fixture(scope="session")
def world() -> GridWorld:
    """The thesis's grid world, the one the library shares in this process (navtactic.grid.world.shared_world)."""
    return shared_world()


ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, fresh: bool = False, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``navtactic ARGS`` from the project root; capture its exit code and what it prints.

    By default the CLI's own entry point (:func:`navtactic.cli.main`) runs in this process, with
    ``sys.argv``, the working directory and the standard streams swapped for the call; an exception
    that escapes it is printed as the interpreter would print it, with exit code 1, so a traceback
    still fails :func:`assert_clean_error`. ``fresh=True`` runs ``python -m navtactic ARGS`` in a new
    process instead (``timeout`` applies there), with the root leading PYTHONPATH so that the checkout
    under test is the one imported: for what needs a process of its own, such as a Ray instance.
    """
    if fresh:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
        return subprocess.run(
            [sys.executable, "-m", "navtactic", *map(str, args)],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=env,
            cwd=ROOT,
        )
    from navtactic.cli import main

    argv = ["navtactic", *map(str, args)]
    out, err = io.StringIO(), io.StringIO()
    saved_argv, saved_cwd, code = sys.argv, os.getcwd(), 0
    sys.argv = argv
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
            except SystemExit as exc:
                if exc.code is None or isinstance(exc.code, int):
                    code = exc.code or 0
                else:  # sys.exit("message"): the interpreter prints it and exits with 1
                    print(exc.code, file=sys.stderr)
                    code = 1
            except BaseException:  # noqa: BLE001 - what the interpreter would print for an uncaught exception
                traceback.print_exc()
                code = 1
    finally:
        sys.argv = saved_argv
        os.chdir(saved_cwd)
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())


def assert_clean_error(proc: subprocess.CompletedProcess, code: int = 2, *words: str) -> None:
    """A bad input: the given exit code, one sentence on stderr naming all ``words``, no traceback."""
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: "), proc.stderr
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])
