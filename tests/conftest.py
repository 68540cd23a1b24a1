"""Shared fixtures: one enumerated thesis world per test session, and a CLI runner (in this process or a fresh one)."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

from navtactic.cpu import pin_numpy_kernels

assert pin_numpy_kernels(), "numpy was imported before the test session could pin its kernels"

import pytest  # noqa: E402

from navtactic.grid.world import GridWorld, shared_world  # noqa: E402


@pytest.fixture(scope="session")
def world() -> GridWorld:
    """The thesis's grid world, the one the library shares in this process (navtactic.grid.world.shared_world)."""
    return shared_world()


ROOT = Path(__file__).resolve().parents[1]
KERNELS = "NAVTACTIC_TEST_KERNELS"
"""The environment variable naming the file the session's background compile writes when it is done."""


def pytest_configure(config: pytest.Config) -> None:
    """Start compiling the batched simulator's kernels in the background, once per test run, before any worker
    starts (workers inherit the variable and wait for it where they need the simulator; the others run meanwhile).
    A run that names only other tests (``pytest tests/test_install.py``) starts none."""
    if hasattr(config, "workerinput") or os.environ.get(KERNELS):
        return
    if hasattr(config.option, "loadscopereorder"):  # xdist: deal files out in collection order (the waiting ones last)
        config.option.loadscopereorder = False
    named = [Path(a.split("::")[0]).resolve() for a in config.args if not a.startswith("-")]
    needed = [ROOT / "tests" / "highway", ROOT / "tests" / "cli" / "test_bench.py"]
    if named and not any(p == n or n.is_relative_to(p) or p.is_relative_to(n) for p in named for n in needed):
        return
    folder = Path(tempfile.mkdtemp(prefix="navtactic-kernels-"))
    os.environ[KERNELS] = str(folder / "done")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    config._navtactic_kernels = (  # type: ignore[attr-defined]
        subprocess.Popen(
            [sys.executable, "-m", "tests.kernels", os.environ[KERNELS]],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        ),
        folder,
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The tests that wait for the background compile run last (xdist deals files out in this order), so the
    workers run everything else while the kernels compile."""
    waiting = [ROOT / "tests" / "highway", ROOT / "tests" / "cli" / "test_bench.py"]
    items.sort(key=lambda item: any(Path(item.path).is_relative_to(w) for w in waiting))


def pytest_unconfigure(config: pytest.Config) -> None:
    started = getattr(config, "_navtactic_kernels", None)
    if started is not None:
        process, folder = started
        process.kill()
        process.wait()
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop(KERNELS, None)


def wait_for_kernels(timeout: float = 900.0) -> None:
    """Wait until the session's background compile (if one runs) has written its file; then the kernels load from
    numba's cache instead of compiling in every worker at once. A failed compile only ends the wait."""
    marker = os.environ.get(KERNELS)
    if not marker:
        return
    deadline = time.monotonic() + timeout
    while not Path(marker).exists() and time.monotonic() < deadline:
        time.sleep(0.2)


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
