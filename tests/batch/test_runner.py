"""The batch runner end to end on tiny scenarios (in-process cells): results, the cache and --reuse, corrupt cells,
comparisons, the navigation level, a policy driven where it was not trained."""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import replace

import pytest

from navtactic.batch.runner import run_batch
from navtactic.batch.store import checksum, read_cell
from navtactic.errors import NavtacticError
from tests.batch.conftest import NEAT_TINY, scenario, text
from tests.conftest import run_cli


def test_a_run_stores_rows_summary_and_plots(reference):
    out, r = reference["out"], reference["result"]
    assert (r["cells"], r["ran"], r["reused"]) == (3, 3, 0)
    header, *rows = text(out / "episodes.csv").splitlines()
    assert len(rows) == 3 * 60 and header.startswith("scenario,experiment,level,policy,algo,params")
    summary = text(out / "summary.csv").splitlines()
    astar = [line for line in summary if ",astar," in line and ",result_value," in line]
    assert len(astar) == 1 and ",1.0,0.0,0.940371,1.0,binomial," in astar[0]  # the oracle solves all 60 grids
    dqn = [line for line in summary if ",dqn," in line and ",result_value," in line]
    assert len(dqn) == 1 and ",2,60,result_value," in dqn[0]  # two seeds, 60 test grids each
    md = text(out / "summary.md")
    # 60 of 60: Clopper-Pearson's exact interval reaches down to 94.04%, where a bootstrap would give [100, 100]
    assert "| astar | — | 60 | 100.00% ± 0.00 [94.04, 100.00]" in md and "navtactic run" in md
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
    assert dqn["a"] == pytest.approx(mean_a, abs=1e-6) and dqn["b"] > dqn["a"]  # summary.csv rounds to 6 digits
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


@pytest.mark.slow  # three NEAT batches, about 11 s; .ci/run runs it after the suite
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
    # the seed-0 training as a kill after generation 2's checkpoint leaves it, its cell not committed
    shutil.rmtree(killed / "policies" / cell.train_key)
    for f in (killed / "cells").iterdir():
        f.unlink()
    work = killed / "policies" / f".{cell.train_key}.training"
    work.mkdir()
    train_policy(replace(cell, train={**cell.train, "options": {**cell.train["options"], "generations": 2}}), work)
    r = run_batch([path], killed, backend="inline", progress=False)
    assert r["ran"] == 2 and not work.exists()
    info = json.loads((killed / "policies" / cell.train_key / "policy.json").read_text())["info"]
    assert info["resumed"] and info["generations"] == 4
    assert text(killed / "summary.csv") == text(plain / "summary.csv")
    # a third folder reuses both trained policies of the first: copied as they are, not trained again
    again = tmp_path / "again"
    r = run_batch([path], again, backend="inline", progress=False, reuse=[plain])
    assert r["ran"] == 2 and text(again / "summary.csv") == text(plain / "summary.csv")
    for key in {c.train_key for c in cells}:
        assert text(again / "policies" / key / "policy.json") == text(plain / "policies" / key / "policy.json")


def test_a_scenario_reuses_the_folders_it_names_relative_to_itself(reference, tmp_path):
    """``reuse`` in a scenario file copies the trained policies of the results folder it names (a path relative
    to the file) as --reuse does: a new folder evaluates the very policies of the reference, trains none."""
    here = tmp_path / "scenarios"
    here.mkdir()
    path = scenario(here)
    rel = os.path.relpath(reference["out"], here)
    path.write_text(
        text(path).replace('name = "tiny"', f'name = "tiny"\nreuse = [{json.dumps(rel)}]'), encoding="utf-8"
    )
    out = tmp_path / "again"
    r = run_batch([path], out, backend="inline", progress=False)
    assert (r["cells"], r["ran"]) == (3, 3) and text(out / "summary.csv") == reference["summary"]
    trained = sorted(p.name for p in (reference["out"] / "policies").iterdir())
    assert sorted(p.name for p in (out / "policies").iterdir()) == trained and len(trained) == 2
    for key in trained:  # copied, not trained again: the same file, its training time included
        assert text(out / "policies" / key / "policy.json") == text(reference["out"] / "policies" / key / "policy.json")
    path.write_text(text(path).replace(json.dumps(rel), '"nowhere"'), encoding="utf-8")
    with pytest.raises(NavtacticError, match="reuse .*nowhere is not a results folder"):
        run_batch([path], tmp_path / "third", backend="inline", progress=False)
    assert not (tmp_path / "third").exists()  # refused before anything is written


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
