"""The ``sumo`` level through the batch runner: IDM+MOBIL and a committed A10 corridor policy (trained_in, found
by --reuse) driven in SUMO on corridor-drop, one row a drive, the same seeds for every policy. The cells run in
this process (inline): their drives one after another, as a worker runs them."""

from __future__ import annotations

import csv

from navtactic.batch.runner import run_batch
from tests.conftest import ROOT

SCENARIO = """
name = "sumo-tiny"

[experiments.a10]
level = "corridor"
seeds = [0]
env = { net = "A10KW", from = "290296351", to = "264308373", simulator = "batched", settings = { residual = 0.5 } }

[experiments.a10.policies.ppo-residual]
algo = "ppo-batched"
budget = 6000000
options = { gamma = 0.99, normalize_reward = true }

[experiments.drop]
level = "sumo"
env = { net = "corridor-drop", from = "ab", to = "cd" }
eval = { episodes = 2, along = 6 }

[experiments.drop.policies.idm]
algo = "idm"

[experiments.drop.policies.ppo-residual]
algo = "ppo-batched"
trained_in = { experiment = "a10", policy = "ppo-residual" }
"""


def test_sumo_experiments_drive_baselines_and_a_reused_policy_in_sumo(tmp_path):
    path = tmp_path / "sumo-tiny.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    out = tmp_path / "out"
    reuse = ROOT / "results" / "corridor-residual" / "batch"
    r = run_batch([path], out, backend="inline", only=["drop"], reuse=[reuse], progress=False)
    assert r["ran"] == 2
    with (out / "episodes.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    drop = [x for x in rows if x["experiment"] == "drop"]
    assert sorted(x["policy"] for x in drop) == ["idm", "idm", "ppo-residual", "ppo-residual"]
    seeds = {p: [x["seed"] for x in drop if x["policy"] == p] for p in ("idm", "ppo-residual")}
    assert seeds["idm"] == seeds["ppo-residual"] and len(set(seeds["idm"])) == 2  # the same drives
    for x in drop:
        if x["policy"] == "idm":  # IDM+MOBIL merges out of the lane that ends and finishes
            assert x["route_completed"] == "True" and x["end"] == "route completed"
            assert 0 < float(x["travel_time"]) < 1195 / 10  # [s] 1,195 m of road at more than 10 m/s
    for x in drop:  # the A10 policy on this road, not on the A10's 2.75 km: it drives (its figures are its own)
        assert float(x["distance_m"]) < 1200.0
        if x["policy"] == "ppo-residual":
            assert float(x["route_progress"]) > 0.1 and float(x["mean_speed"]) > 5.0
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert "sumo-tiny / drop (sumo)" in md and "route completion" in md
