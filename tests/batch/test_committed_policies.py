"""Every trained policy committed under results/*/batch is still found by its scenario: the training keys that
the scenario's cells resolve to today are the folders there, so ``--reuse`` copies them instead of training
again (an option added to a learner must leave the keys of the policies trained before it alone)."""

from __future__ import annotations

import json

import pytest

from navtactic.batch.runner import load_cells, preflight
from tests.conftest import ROOT

BATCHES = sorted(p.parent for p in (ROOT / "results").glob("*/batch/batch.json"))


def test_there_are_committed_policy_folders():
    assert len(BATCHES) >= 3


@pytest.mark.parametrize("batch", BATCHES, ids=lambda p: p.parent.name)
def test_the_scenario_resolves_to_the_committed_policies(batch):
    record = json.loads((batch / "batch.json").read_text(encoding="utf-8"))
    files = [ROOT / s["file"] for s in record["scenarios"].values()]
    scenarios, cells = load_cells(files)
    if record.get("only"):
        cells = [c for c in cells if c.experiment in record["only"]]
    keys = {c.train_key for c in preflight(scenarios, cells) if c.train is not None}
    stored = {p.name for p in (batch / "policies").iterdir() if p.is_dir() and not p.name.startswith(".")}
    assert keys and keys <= stored, sorted(keys - stored)


def test_the_quickstart_drives_its_committed_policy_and_trains_only_its_smoke_tests():
    """The quickstart's ``trained`` experiment resolves to a policy of the folder its ``reuse`` names (so the main
    job copies it, never trains 15 M steps of ppo-batched), and every other policy it trains is a tiny one."""
    path = ROOT / "scenarios" / "quickstart.toml"
    scenarios, cells = load_cells([path])
    ((_, quickstart),) = scenarios.values()
    folders = [path.parent / r for r in quickstart.reuse]
    stored = {p.name for f in folders for p in (f / "policies").iterdir()}
    cells = preflight(scenarios, cells)
    committed = {c.train_key for c in cells if c.experiment == "trained" and c.train is not None}
    assert len(committed) == 1 and committed <= stored
    driven = {c.experiment for c in cells if c.train_key in committed}
    assert driven == {"trained", "highway", "corridor", "sumo"}  # the committed policy drives on every road
    specs = quickstart.experiments
    budgets = {specs[c.experiment].policies[c.policy].budget for c in cells if c.train_key not in committed}
    budgets.discard(None)  # baselines, and policies trained in another experiment
    assert budgets == {
        300,
        256,
        3,
        1,
    }  # the smoke tests: dqn 300 updates, ppo 256 steps, neat 3 generations, Q-learning 1 epoch
