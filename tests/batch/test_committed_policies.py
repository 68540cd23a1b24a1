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
