"""benchmarks/tactical_learners.py: its report gathered from a batch folder of its scenario, rebuilt from its JSON."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from navtactic.artifacts import atomic_write_json
from navtactic.batch.cells import unique
from navtactic.batch.runner import load_cells
from navtactic.batch.store import write_cell
from navtactic.errors import NavtacticError
from tests.conftest import ROOT


def load_benchmark(name: str):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


tl = load_benchmark("tactical_learners")


def episode(i: int, corridor: bool) -> dict:
    """Evaluation episode ``i``: every other one crashes (and on the corridor does not finish its route)."""
    odd = i % 2 == 1
    return {
        "episode": i,
        "seed": 1_000_000 + i,
        "steps": 200,
        "seconds": 40.0,
        "episode_return": 0.5 + odd,
        "progress_m": 500.0 + 10 * odd,
        "mean_speed": 20.0 + odd,
        "collision": odd,
        "offroad": False,
        "time_limit": not odd,
        "route_completed": (not odd) if corridor else None,
    }


def fake_batch(out: Path, scenario: Path) -> None:
    """A batch folder of ``scenario`` as the runner leaves it, without training or driving anything: its
    record, each cell's file (its evaluation's episodes) and each trained policy's sidecar."""
    scenarios, cells = load_cells([scenario])
    record = {
        "scenarios": {
            n: {"file": str(p), "scenario": s.model_dump(mode="json", by_alias=True)} for n, (p, s) in scenarios.items()
        },
        "cells": [c.to_dict() for c in cells],
        "only": None,
    }
    atomic_write_json(out / "batch.json", record)
    for i, cell in enumerate(unique(cells)):
        rows = [episode(j, cell.level == "corridor") for j in range(cell.evaluation["episodes"])]
        write_cell(out, cell, rows, {"train": 0.0, "eval": 1.5})
        if cell.train_key is not None:
            atomic_write_json(
                out / "policies" / cell.train_key / "policy.json", {"train_steps": 1000 + i, "train_seconds": 60.0}
            )


def test_the_shipped_scenario_gives_every_run_and_evaluation_of_the_committed_report(tmp_path):
    committed = json.loads((ROOT / "results" / "tactical-learners.json").read_text(encoding="utf-8"))
    fake_batch(tmp_path, ROOT / "scenarios" / "tactical-learners.toml")
    d = tl.gather(tmp_path, ["python", "benchmarks/tactical_learners.py"])
    runs = {r["name"]: r for r in d["runs"]}
    assert set(runs) == {r["name"] for r in committed["runs"]}
    for old in committed["runs"]:  # where the old script evaluated a run, the scenario does too
        new = runs[old["name"]]
        assert (new["algo"], new["seed"], new.get("env"), new.get("sim")) == (
            old["algo"],
            old["seed"],
            old.get("env"),
            old.get("sim"),
        )
        assert (new.get("minutes"), new.get("set"), new.get("steps")) == (
            old.get("minutes"),
            old.get("set"),
            old.get("steps"),
        ), old["name"]
        for field in ("evaluation", "batched_evaluation", "corridor_evaluation"):
            if old[field]:
                assert new[field], (old["name"], field)
                assert new[field]["episodes"] == old[field]["episodes"], (old["name"], field)
                simulator = "batched" if field == "batched_evaluation" else "stock"
                assert new[field]["simulator"] == old[field].get("simulator", simulator) == simulator, old["name"]
    assert set(d["baselines"]) == set(committed["baselines"]) == set(d["corridor_baselines"])
    assert (d["episodes"], d["corridor_episodes"]) == (committed["episodes"], committed["corridor_episodes"])
    sac = runs["sac-s1"]["evaluation"]
    assert sac["collision_rate"] == 0.5 and sac["mean_speed"] == 20.5 and sac["eval_seconds"] == 1.5
    assert runs["sac-corridor-s0"]["corridor_evaluation"]["route_completion_rate"] == 0.5
    text = tl.report(d)
    assert "| SAC trained on the corridor (`sac`) | corridor | 3 |" in text
    assert f"ran the cells of `{ROOT / 'scenarios' / 'tactical-learners.toml'}`" in text


def test_a_missing_cell_is_an_error_naming_it(tmp_path):
    fake_batch(tmp_path, ROOT / "scenarios" / "tactical-learners.toml")
    victim = next((tmp_path / "cells").glob("*.json"))
    victim.unlink()
    with pytest.raises(NavtacticError, match=f"no finished cell {victim.stem}"):
        tl.gather(tmp_path, ["x"])


def test_report_only_rebuilds_the_committed_report_byte_for_byte(tmp_path, monkeypatch):
    (tmp_path / "tactical-learners.json").write_bytes((ROOT / "results" / "tactical-learners.json").read_bytes())
    monkeypatch.setattr(sys, "argv", ["tactical_learners.py", "--report-only", "--results", str(tmp_path)])
    tl.main()
    assert (tmp_path / "tactical-learners.md").read_bytes() == (ROOT / "results" / "tactical-learners.md").read_bytes()


TINY = """
name = "tiny-learners"
[experiments.highway-fast]
level = "highway"
seeds = [0]
eval = { episodes = 2 }
[experiments.highway-fast.policies.idm]
algo = "idm"
[experiments.highway-fast.policies.sac]
algo = "sac"
budget = 300
[experiments.batched]
level = "highway"
seeds = [0]
env = { simulator = "batched" }
eval = { episodes = 2 }
[experiments.batched.policies.sac-stock]
algo = "sac"
trained_in = { experiment = "highway-fast", policy = "sac" }
[experiments.corridor]
level = "corridor"
seeds = [0]
eval = { episodes = 1 }
[experiments.corridor.policies.idm]
algo = "idm"
[experiments.corridor.policies.sac-highway]
algo = "sac"
trained_in = { experiment = "highway-fast", policy = "sac" }
"""


@pytest.mark.slow  # five cells, each in a process of its own: about a minute on two busy cores
def test_a_tiny_scenario_runs_gathers_and_renders(tmp_path, monkeypatch):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TINY, encoding="utf-8")
    d = tl.measure(None, 1, scenario, tmp_path / "run")
    (run,) = d["runs"]
    assert (run["name"], run["train_steps"], run["steps"]) == ("sac-s0", 300, 300)
    assert run["steps_per_second"] == round(300 / run["train_seconds"], 1)
    assert [run[f]["episodes"] for f in ("evaluation", "batched_evaluation", "corridor_evaluation")] == [2, 2, 1]
    assert (run["evaluation"]["simulator"], run["batched_evaluation"]["simulator"]) == ("stock", "batched")
    assert "route_completion_rate" in run["corridor_evaluation"] and set(d["corridor_baselines"]) == {"idm"}
    assert d["baselines"]["idm"]["collision_rate"] == 0.0
    text = tl.report(d)
    assert "| sac-s0 | " in text and "| IDM+MOBIL (`idm`) | — |" in text and "experiment `batched`" in text
    atomic_write_json(tmp_path / "tactical-learners.json", d)
    monkeypatch.setattr(sys, "argv", ["tactical_learners.py", "--report-only", "--results", str(tmp_path)])
    tl.main()
    assert (tmp_path / "tactical-learners.md").read_text(encoding="utf-8") == text


def test_safety_at_scale_rates_carry_exact_poisson_intervals_and_pool_the_seeds():
    safety = load_benchmark("safety_at_scale")
    assert safety.poisson_interval(0, 1.0) == pytest.approx((0.0, 3.6889), abs=1e-4)  # Garwood's table
    assert safety.poisson_interval(10, 2.0) == pytest.approx((4.7954 / 2, 18.3904 / 2), abs=1e-4)
    row = {"experiment": "e", "policy": "p", "episodes": 10, "offroad": 0, "mean_speed": 20.0}
    d = {
        "command": "python benchmarks/safety_at_scale.py",
        "episodes": 10,
        "seed": 0,
        "environment": {"cpus": 2, "python": "3.11", "loadavg_1min_end": 1.0},
        "rows": [{**row, "seed": 0, "collisions": 1, "km": 4.0}, {**row, "seed": 1, "collisions": 3, "km": 6.0}],
    }
    text = safety.report(d)
    assert "| e/p | 0 | 10 | 4 | 1 | 250.00 [" in text
    assert "| **e/p, 2 seeds pooled** | — | 20 | 10 | 4 | 400.00 [" in text
