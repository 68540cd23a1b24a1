"""One cell's work: its policy trained in its own process (no fork pool), resumed from a killed training's checkpoint,
refused when its learner's defaults changed under a running batch."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from tests.batch.conftest import NEAT_TINY, TINY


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


def test_a_killed_training_resumes_from_the_learners_checkpoint(tmp_path, capsys):
    """A cell whose training died after a checkpoint goes on from it, and ends as an uninterrupted one."""
    from navtactic.batch.cells import expand
    from navtactic.batch.schema import load_scenario
    from navtactic.batch.worker import ensure_policy, train_policy

    path = tmp_path / "neat.toml"
    path.write_text(NEAT_TINY, encoding="utf-8")
    cell = next(c for c in expand(load_scenario(path)) if c.seed == 0)
    plain = ensure_policy(cell, tmp_path / "plain")
    # the same training stopped at generation 2 (its checkpoint), as a kill after a checkpoint leaves it
    killed = tmp_path / "killed" / "policies"
    work = killed / f".{cell.train_key}.training"
    work.mkdir(parents=True)
    train_policy(replace(cell, train={**cell.train, "options": {**cell.train["options"], "generations": 2}}), work)
    assert json.loads((work / "checkpoint.json").read_text())["generation"] == 2
    resumed = ensure_policy(cell, tmp_path / "killed")
    assert resumed == killed / cell.train_key and not work.exists()
    info = json.loads((resumed / "policy.json").read_text())["info"]
    assert info["resumed"] and info["generations"] == 4
    assert json.loads((resumed / "genome.json").read_text()) == json.loads((plain / "genome.json").read_text())
    # a training folder without a checkpoint (killed before the first) starts afresh, and says so
    cell1 = next(c for c in expand(load_scenario(path)) if c.seed == 1)
    partial = killed / f".{cell1.train_key}.training"
    partial.mkdir()
    (partial / "partial.bin").write_bytes(b"\0")
    capsys.readouterr()
    fresh = ensure_policy(cell1, tmp_path / "killed")
    assert "holds no checkpoint of neat; training afresh." in capsys.readouterr().err
    assert not json.loads((fresh / "policy.json").read_text())["info"]["resumed"]
    assert not (fresh / "partial.bin").exists() and not partial.exists()
    assert sorted(p.name for p in killed.iterdir()) == sorted([cell.train_key, cell1.train_key])  # no lock left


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


def test_a_resume_that_fails_for_another_reason_ends_the_cell_instead_of_training_afresh(monkeypatch, tmp_path):
    """Only a checkpoint that cannot be resumed (CheckpointError) starts a training afresh; any other error of the
    resumed training (a bad option, a broken environment) ends the cell with its sentence, and the folder with the
    checkpoint stays for the next try."""
    from navtactic.batch.cells import expand
    from navtactic.batch.schema import load_scenario
    from navtactic.batch.worker import ensure_policy, train_policy
    from navtactic.errors import NavtacticError
    from navtactic.grid.level import GridLevel

    path = tmp_path / "neat.toml"
    path.write_text(NEAT_TINY, encoding="utf-8")
    cell = next(c for c in expand(load_scenario(path)) if c.seed == 0)
    work = tmp_path / "out" / "policies" / f".{cell.train_key}.training"
    work.mkdir(parents=True)
    train_policy(replace(cell, train={**cell.train, "options": {**cell.train["options"], "generations": 2}}), work)
    calls = []

    def broken(self, learner, train, out, resume=False):
        calls.append(resume)
        raise NavtacticError("the environment broke")

    monkeypatch.setattr(GridLevel, "train", broken)
    with pytest.raises(NavtacticError, match="the environment broke"):
        ensure_policy(cell, tmp_path / "out")
    assert calls == [True] and (work / "checkpoint.json").is_file()  # not retrained from zero, checkpoint kept
