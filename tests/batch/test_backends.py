"""Where cells run: the local pool of spawned processes after kill -9 and SIGTERM, and Ray, against the in-process
reference run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.batch.conftest import NEAT_TINY, scenario, text
from tests.conftest import ROOT, run_cli


@pytest.mark.slow  # a real batch killed and rerun in fresh processes: about 20 s; .ci/run runs it after the suite
def test_killed_mid_way_resumes_to_the_same_summary(reference, tmp_path):
    path = scenario(tmp_path)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen(
        [sys.executable, "-m", "navtactic", "run", str(path), "--out", str(out), "--workers", "1"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and not list((out / "cells").glob("*.json")):
            assert proc.poll() is None, "the batch ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # kill -9 the command and its worker processes
        proc.wait()
    done = list((out / "cells").glob("*.json"))
    assert 1 <= len(done) < 3, "the kill came too late to test a resume"
    assert not (out / "summary.csv").exists()
    proc = run_cli("run", path, "--out", out, "--workers", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["ran"] == 3 - len(done) and result["reused"] == len(done)
    assert text(out / "summary.csv") == reference["summary"]


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow  # two batches killed in fresh processes: about 15 s; .ci/run runs it after the suite
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "kill-9"])
def test_a_batch_killed_alone_leaves_no_worker_training(tmp_path, sig):
    """SIGTERM to the batch process alone (not its process group) ends it with 143 and ends its workers;
    after kill -9 of it alone, its workers notice their parent is gone and end too."""
    path = tmp_path / "long.toml"
    path.write_text(NEAT_TINY.replace("budget = 4", "budget = 100000"), encoding="utf-8")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen(
        [sys.executable, "-m", "navtactic", "run", str(path), "--out", str(out), "--workers", "2"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        text=True,
    )
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(list((out / "policies").glob(".*.training"))) < 2:
            assert proc.poll() is None, "the batch ended before it could be killed"
            time.sleep(0.1)
        workers = _children(proc.pid)
        assert len(workers) >= 2, "the two trainings run in worker processes"
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=60)
        if sig == signal.SIGTERM:
            assert proc.returncode == 143 and err.strip().splitlines()[-1] == "terminated.", err
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(map(_alive, workers)):
            time.sleep(0.2)
        assert not any(map(_alive, workers)), "a worker went on after its batch was killed"
    finally:
        for pid in [proc.pid, *workers]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        proc.wait()
    assert not list((out / "cells").glob("*.json"))  # nothing half-done was committed


def test_the_sigterm_handler_leaves_forked_processes_the_default():
    """The CLI's SIGTERM handler raises in the process that installed it; a process forked from it (a learner's
    fork pool, whose terminate sends SIGTERM and waits) dies of the signal as it would without the handler."""
    import multiprocessing

    from navtactic.cli import Terminated, _terminated

    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        child = multiprocessing.get_context("fork").Process(target=time.sleep, args=(60,))
        child.start()
        child.terminate()
        child.join(30)
        assert child.exitcode == -signal.SIGTERM
        with pytest.raises(Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.mark.slow  # a Ray instance and three fresh workers: about 25 s; .ci/run runs it after the suite
def test_ray_gives_the_same_results_as_the_local_pool(reference, tmp_path, monkeypatch):
    # Ray runs its workers at niceness 15; beside the suite's other test processes they would wait
    # minutes for a core. At 0 they share the cores as the local pool's workers do.
    monkeypatch.setenv("RAY_worker_niceness", "0")
    out = tmp_path / "ray"
    proc = run_cli("run", reference["path"], "--out", out, "--backend", "ray", "--workers", "2", "--json", fresh=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1])["ran"] == 3
    assert text(out / "summary.csv") == reference["summary"]
    assert text(out / "episodes.csv") == text(reference["out"] / "episodes.csv")
