"""The batch runner end to end on tiny scenarios: results, the cache, kill -9 and resume, corrupt cells, report."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from navtactic.batch.runner import run_batch
from navtactic.batch.store import checksum, read_cell
from tests.conftest import ROOT, run_cli

TINY = """
name = "tiny"

[experiments.grid]
level = "grid"
seeds = [0, 1]
env = {{ train_grids = 200, test_grids = 60 }}
eval = {{ split = "test" }}

[experiments.grid.policies.astar]
algo = "astar"

[experiments.grid.policies.dqn]
algo = "dqn"
budget = {budget}
options = {{ envs = 64, batch = 64, eval_every = 20, hidden = [16, 16] }}
{extra}
"""


def scenario(tmp_path: Path, name: str = "tiny.toml", budget: int = 20, extra: str = "") -> Path:
    path = tmp_path / name
    path.write_text(TINY.format(budget=budget, extra=extra), encoding="utf-8")
    return path


def text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """An uninterrupted run of the tiny scenario, shared by the tests that compare against it."""
    tmp = tmp_path_factory.mktemp("ref")
    path = scenario(tmp)
    out = tmp / "out"
    result = run_batch([path], out, backend="inline", progress=False)
    return {"path": path, "out": out, "result": result, "summary": text(out / "summary.csv")}


def test_a_run_stores_rows_summary_and_plots(reference):
    out, r = reference["out"], reference["result"]
    assert (r["cells"], r["ran"], r["reused"]) == (3, 3, 0)
    header, *rows = text(out / "episodes.csv").splitlines()
    assert len(rows) == 3 * 60 and header.startswith("scenario,experiment,level,policy,algo,params")
    summary = text(out / "summary.csv").splitlines()
    astar = [line for line in summary if ",astar," in line and ",result_value," in line]
    assert len(astar) == 1 and ",1.0,0.0,1.0,1.0," in astar[0]  # the oracle solves every grid
    dqn = [line for line in summary if ",dqn," in line and ",result_value," in line]
    assert len(dqn) == 1 and ",2,60,result_value," in dqn[0]  # two seeds, 60 test grids each
    md = text(out / "summary.md")
    assert "| astar | — | 60 | 100.00% ± 0.00 [100.00, 100.00]" in md and "navtactic run" in md
    assert "torch" in md and (out / "plot-tiny-grid.png").stat().st_size > 1000
    assert len(list((out / "policies").iterdir())) == 2  # two dqn seeds; the oracle trains nothing


def test_rerunning_reuses_everything_and_report_rebuilds_the_same_tables(reference, tmp_path):
    out = reference["out"]
    before = {p.name: p.stat().st_mtime_ns for p in (out / "cells").iterdir()}
    md = text(out / "summary.md")
    r = run_batch([reference["path"]], out, backend="inline", progress=False)
    assert (r["ran"], r["reused"]) == (0, 3)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cells").iterdir()} == before
    for name in ("summary.csv", "summary.md", "episodes.csv"):
        (out / name).unlink()
    proc = run_cli("report", out, "--json")
    assert proc.returncode == 0, proc.stderr
    assert text(out / "summary.csv") == reference["summary"]
    assert text(out / "summary.md") == md
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cells").iterdir()} == before


def test_changed_options_retrain_only_what_they_change(reference, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(reference["out"], out)
    policies = set(os.listdir(out / "policies"))
    path = scenario(tmp_path, budget=21)  # the dqn budget changes: its two cells retrain, the oracle does not
    r = run_batch([path], out, backend="inline", progress=False)
    assert (r["ran"], r["reused"]) == (2, 1)
    assert len(set(os.listdir(out / "policies")) - policies) == 2
    # evaluation episodes change: every cell is evaluated again, nothing retrains
    path = (
        scenario(tmp_path, budget=21)
        .read_text(encoding="utf-8")
        .replace('split = "test"', 'split = "test", episodes = 30')
    )
    (tmp_path / "tiny.toml").write_text(path, encoding="utf-8")
    trained = {p.parent.name: p.stat().st_mtime_ns for p in (out / "policies").glob("*/batch-train.json")}
    r = run_batch([tmp_path / "tiny.toml"], out, backend="inline", progress=False)
    assert (r["ran"], r["reused"]) == (3, 0)
    assert {p.parent.name: p.stat().st_mtime_ns for p in (out / "policies").glob("*/batch-train.json")} == trained
    assert ",30,result_value," in text(out / "summary.csv")
    # dqn's default gamma given explicitly, and other evaluation episodes: the same trained policies serve
    path = path.replace("episodes = 30", "episodes = 40").replace("[16, 16] }", "[16, 16], gamma = 0.9 }")
    (tmp_path / "tiny.toml").write_text(path, encoding="utf-8")
    r = run_batch([tmp_path / "tiny.toml"], out, backend="inline", progress=False)
    assert (r["ran"], r["reused"]) == (3, 0)
    assert {p.parent.name: p.stat().st_mtime_ns for p in (out / "policies").glob("*/batch-train.json")} == trained


def test_a_corrupt_or_partial_cell_is_redone(reference, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(reference["out"], out)
    cells = sorted((out / "cells").iterdir())
    good = text(cells[0])
    cells[0].write_text(good[: len(good) // 2], encoding="utf-8")  # a partial file
    data = json.loads(text(cells[1]))
    data["rows"][0]["solved"] = not data["rows"][0]["solved"]  # a changed row: the checksum fails
    cells[1].write_text(json.dumps(data), encoding="utf-8")
    assert read_cell(out, cells[0].stem) is None and read_cell(out, cells[1].stem) is None
    r = run_batch([reference["path"]], out, backend="inline", progress=False)
    assert (r["ran"], r["reused"]) == (2, 1)
    assert text(out / "summary.csv") == reference["summary"]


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


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "kill-9"])
def test_a_batch_killed_alone_leaves_no_worker_training(tmp_path, sig):
    """SIGTERM to the batch process alone (not its process group) ends it with 143 and ends its workers;
    after kill -9 of it alone, its workers notice their parent is gone and end too."""
    path = tmp_path / "long.toml"
    path.write_text(NEAT_TINY.replace("budget = 8", "budget = 100000"), encoding="utf-8")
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


def test_compare_sets_two_result_sets_side_by_side(reference, tmp_path):
    import shutil

    out = tmp_path / "b"
    shutil.copytree(reference["out"], out)
    # B's dqn solves every test grid of seed 0: a difference compare must show
    for cell in (out / "cells").iterdir():
        data = json.loads(text(cell))
        if data["cell"]["algo"] == "dqn" and data["cell"]["seed"] == 0:
            for row in data["rows"]:
                row.update(solved=True, steps=row["optimal_steps"], extra_steps=0)
            data["sha256"] = checksum(data["cell"], data["rows"])
            cell.write_text(json.dumps(data), encoding="utf-8")
    md = tmp_path / "cmp.md"
    proc = run_cli("compare", reference["out"], out, "--out", md, "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    rows = {(r["policy"], r["metric"]): r for r in result["rows"]}
    assert rows["astar", "result_value"]["difference"] == 0 and rows["astar", "result_value"]["p"] == 1
    dqn = rows["dqn", "result_value"]
    assert dqn["over"] == "seeds" and dqn["n_a"] == dqn["n_b"] == 2
    summary = [line for line in reference["summary"].splitlines() if ",dqn," in line and ",result_value," in line][0]
    mean_a = float(summary.split(",result_value,")[1].split(",")[0])
    assert dqn["a"] == pytest.approx(mean_a) and dqn["b"] > dqn["a"]
    assert "| grid | dqn | result value |" in md.read_text(encoding="utf-8")


def test_navigation_routers_against_a_star(tmp_path):
    path = tmp_path / "nav.toml"
    path.write_text(
        """
name = "nav"
[experiments.drt]
level = "navigation"
seeds = [0]
env = { net = "DRT", from = "143308562#2", to = "318210389#0", closures = ["143308542#8"] }
eval = { random_queries = 2 }
[experiments.drt.policies.dijkstra]
algo = "dijkstra"
[experiments.drt.policies.qlearning]
algo = "qlearning"
budget = 1
""",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    r = run_batch([path], out, backend="inline", progress=False)
    assert (r["cells"], r["ran"]) == (2, 2)
    rows = {}
    for cell in (out / "cells").iterdir():
        data = json.loads(text(cell))
        rows[data["cell"]["algo"]] = data["rows"]
    assert len(rows["dijkstra"]) == 3 and all(row["found"] and row["optimal"] for row in rows["dijkstra"])
    assert all("143308542#8" not in (row["from"], row["to"]) for row in rows["dijkstra"])
    q = rows["qlearning"]
    assert [(row["from"], row["to"]) for row in q] == [(row["from"], row["to"]) for row in rows["dijkstra"]]
    assert all(row["cost"] >= row["optimal_cost"] - 1e-9 for row in q if row["found"])
    assert "| dijkstra | — | 3 | 100.00%" in text(out / "summary.md")


def test_a_neat_cell_evaluates_its_genomes_in_its_own_process(monkeypatch, tmp_path):
    """A cell is one process: NEAT must not fork a pool inside it (inside a Ray worker that can hang)."""
    import navtactic.grid.job as job
    from navtactic.batch.cells import Cell
    from navtactic.batch.worker import train_policy

    seen = []
    monkeypatch.setattr(job, "train_with", lambda j, trainer: seen.append(j))
    train = {
        "level": "grid",
        "algo": "neat",
        "seed": 0,
        "options": {"generations": 2},
        "spec": {"grid_size": 6, "walls": 1, "minus": 1, "plus": 1, "reward": "thesis"},
        "split": {"train_grids": 10, "test_grids": 5, "split_seed": 0},
    }
    train_policy(Cell("s", "e", "grid", "neat", "neat", {}, 0, train, {}), tmp_path)
    assert seen[0].options == {"generations": 2, "workers": 1}


def test_a_killed_training_resumes_from_the_learners_checkpoint(tmp_path):
    """A cell whose training died after a checkpoint goes on from it, and ends as an uninterrupted one."""
    from navtactic.batch.cells import expand
    from navtactic.batch.schema import load_scenario
    from navtactic.batch.worker import ensure_policy, train_policy

    path = tmp_path / "neat.toml"
    path.write_text(
        TINY.format(budget=0, extra="").split("[experiments.grid.policies.astar]")[0]
        + '[experiments.grid.policies.neat]\nalgo = "neat"\nbudget = 8\n'
        + 'options = { checkpoint_every = 2, train_sample = 0 }\nneat = { "NEAT.pop_size" = 12 }\n',
        encoding="utf-8",
    )
    cell = next(c for c in expand(load_scenario(path)) if c.seed == 0)
    plain = ensure_policy(cell, tmp_path / "plain")
    # the same training stopped at generation 4 (its checkpoint), as a kill after a checkpoint leaves it
    killed = tmp_path / "killed" / "policies"
    work = killed / f".{cell.train_key}.training"
    work.mkdir(parents=True)
    train_policy(replace(cell, train={**cell.train, "options": {**cell.train["options"], "generations": 4}}), work)
    assert json.loads((work / "checkpoint.json").read_text())["generation"] == 4
    resumed = ensure_policy(cell, tmp_path / "killed")
    assert resumed == killed / cell.train_key and not work.exists()
    info = json.loads((resumed / "policy.json").read_text())["info"]
    assert info["resumed"] and info["generations"] == 8
    assert json.loads((resumed / "genome.json").read_text()) == json.loads((plain / "genome.json").read_text())
    # a training folder without a checkpoint (killed before the first) starts afresh
    cell1 = next(c for c in expand(load_scenario(path)) if c.seed == 1)
    partial = killed / f".{cell1.train_key}.training"
    partial.mkdir()
    (partial / "partial.bin").write_bytes(b"\0")
    fresh = ensure_policy(cell1, tmp_path / "killed")
    assert not json.loads((fresh / "policy.json").read_text())["info"]["resumed"]
    assert not (fresh / "partial.bin").exists() and not partial.exists()
    assert sorted(p.name for p in killed.iterdir()) == sorted([cell.train_key, cell1.train_key])  # no lock left


NEAT_TINY = (
    TINY.format(budget=0, extra="").split("[experiments.grid.policies.astar]")[0]
    + '[experiments.grid.policies.neat]\nalgo = "neat"\nbudget = 8\n'
    + 'options = { checkpoint_every = 2, train_sample = 0 }\nneat = { "NEAT.pop_size" = 12 }\n'
)


def test_a_rerun_batch_resumes_a_killed_training_and_reuse_copies_finished_policies(tmp_path):
    """The runner keeps a training folder a kill left and the rerun goes on from its checkpoint; --reuse
    copies a policy of the same training inputs from another results folder instead of training it."""
    from navtactic.batch.runner import load_cells, preflight
    from navtactic.batch.worker import train_policy

    path = tmp_path / "neat.toml"
    path.write_text(NEAT_TINY, encoding="utf-8")
    plain, killed = tmp_path / "plain", tmp_path / "killed"
    run_batch([path], plain, backend="inline", progress=False)
    run_batch([path], killed, backend="inline", progress=False)
    cells = preflight(*load_cells([path]))
    cell = next(c for c in cells if c.seed == 0)
    # the seed-0 training as a kill after generation 4's checkpoint leaves it, its cell not committed
    shutil.rmtree(killed / "policies" / cell.train_key)
    for f in (killed / "cells").iterdir():
        f.unlink()
    work = killed / "policies" / f".{cell.train_key}.training"
    work.mkdir()
    train_policy(replace(cell, train={**cell.train, "options": {**cell.train["options"], "generations": 4}}), work)
    r = run_batch([path], killed, backend="inline", progress=False)
    assert r["ran"] == 2 and not work.exists()
    info = json.loads((killed / "policies" / cell.train_key / "policy.json").read_text())["info"]
    assert info["resumed"] and info["generations"] == 8
    assert text(killed / "summary.csv") == text(plain / "summary.csv")
    # a third folder reuses both trained policies of the first: copied as they are, not trained again
    again = tmp_path / "again"
    r = run_batch([path], again, backend="inline", progress=False, reuse=[plain])
    assert r["ran"] == 2 and text(again / "summary.csv") == text(plain / "summary.csv")
    for key in {c.train_key for c in cells}:
        assert text(again / "policies" / key / "policy.json") == text(plain / "policies" / key / "policy.json")


def test_a_cell_whose_learner_defaults_changed_since_the_batch_began_is_refused(monkeypatch, tmp_path):
    """The training key is made from the configuration resolved when the batch starts; a worker that would
    train with other defaults (the code changed under a running batch) stops in one sentence instead of
    storing a policy under a key that does not describe it."""
    from navtactic.batch.runner import load_cells, preflight
    from navtactic.batch.worker import ensure_policy
    from navtactic.errors import NavtacticError
    from navtactic.grid.options import FastNeatOptions
    from tests.batch.test_cells import patch_default

    path = tmp_path / "neat.toml"
    path.write_text(
        TINY.format(budget=0, extra="").split("[experiments.grid.policies.astar]")[0]
        + '[experiments.grid.policies.neat]\nalgo = "neat"\nbudget = 2\n'
        + 'options = { train_sample = 0 }\nneat = { "NEAT.pop_size" = 12 }\n',
        encoding="utf-8",
    )
    scenarios, cells = load_cells([path])
    cell = next(c for c in preflight(scenarios, cells) if c.seed == 0)
    patch_default(monkeypatch, FastNeatOptions, "encoding", "thesis")
    with pytest.raises(NavtacticError, match="changed since this batch began"):
        ensure_policy(cell, tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out" / "policies").iterdir()) == []  # nothing trained, no lock
    monkeypatch.undo()
    assert (ensure_policy(cell, tmp_path / "out") / "policy.json").is_file()


TRANSFER = """
name = "transfer"

[experiments.h]
level = "highway"
seeds = [0]
env = { scenario = "highway-fast", settings = { duration = 4 } }
eval = { episodes = 2 }

[experiments.h.policies.ppo]
algo = "ppo"
budget = 64
options = { n_steps = 32, batch_size = 32, n_epochs = 1, net_arch = [8, 8] }

[experiments.short]
level = "highway"
env = { scenario = "highway-fast", settings = { duration = 2, vehicles_density = 2.0 } }
eval = { episodes = 2 }

[experiments.short.policies.ppo]
algo = "ppo"
trained_in = { experiment = "h", policy = "ppo" }
"""


def test_a_policy_trained_in_one_experiment_drives_in_another(tmp_path):
    path = tmp_path / "transfer.toml"
    path.write_text(TRANSFER, encoding="utf-8")
    out = tmp_path / "out"
    r = run_batch([path], out, backend="inline", progress=False)
    assert (r["cells"], r["ran"]) == (2, 2)
    assert len(list((out / "policies").iterdir())) == 1  # trained once, in experiment h
    cells = {c["experiment"]: c for c in json.loads(text(out / "batch.json"))["cells"]}
    assert cells["short"]["train_key"] == cells["h"]["train_key"]
    rows = {e: read_cell(out, c["key"])["rows"] for e, c in cells.items()}
    assert all(len(v) == 2 for v in rows.values())
    assert max(row["seconds"] for row in rows["short"]) <= 2.0 + 1e-9  # this experiment's 2 s time limit
    assert max(row["seconds"] for row in rows["h"]) > 2.0 or any(row["collision"] for row in rows["h"])
    summary = text(out / "summary.csv")
    assert "transfer,short,highway,ppo," in summary and "transfer,h,highway,ppo," in summary
