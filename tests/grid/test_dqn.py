"""The two deep Q-learners: tiny runs beat random play, save/load round trips, same seed same numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from navtactic.grid.job import GridTrainJob
from navtactic.grid.level import evaluate_policy_dir, train_grid_policy
from navtactic.grid.metrics import evaluate
from navtactic.grid.world import GridSpec
from navtactic.registry import load_policy

FAST = {"updates": 250, "envs": 256, "batch": 256, "eval_every": 125, "target_every": 50, "threads": 1}


def random_rate(world, grids):
    rng = np.random.default_rng(0)
    return evaluate(world, grids, lambda obs: rng.integers(4, size=len(obs))).solved_rate


@pytest.fixture(scope="module")
def dqn_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dqn")
    return out, train_grid_policy(
        GridTrainJob(algo="dqn", seed=1, out=out, train_grids=3000, test_grids=500, options=dict(FAST), progress=False)
    )


def test_dqn_clearly_beats_random(dqn_run, world):
    out, summary = dqn_run
    _, test = world.split(3000, 500, 0)
    base = random_rate(world, test)
    assert base < 0.2
    assert summary["metrics"]["test"]["solved_rate"] > base + 0.4
    for name in ("qnet.pt", "policy.json", "curve.csv", "training.png"):
        assert (out / name).is_file()
    assert (out / "training.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_sidecar_and_round_trip(dqn_run, world):
    out, summary = dqn_run
    sidecar = json.loads((out / "policy.json").read_text())
    assert sidecar["kind"] == "dqn" and sidecar["seed"] == 1
    assert sidecar["split"] == {"train_grids": 3000, "test_grids": 500, "split_seed": 0}
    assert "torch" in sidecar["versions"] and sidecar["config"]["hidden"] == [256, 256]
    policy, _ = load_policy(out)
    metrics, _ = evaluate_policy_dir(out, "test")
    assert metrics.to_dict() == summary["metrics"]["test"]
    state = torch.load(out / "qnet.pt", weights_only=True)
    assert set(state) == set(policy.net.state_dict())


def test_dqn_thesis_learns_and_repeats(tmp_path, world):
    """Algorithm 1 as written (SGD, no replay) fits a small training set over repeated epochs, the same
    for the same seed. Ten epochs of the 30 grids solve more than half of them (random play 3%; 30 epochs
    87%, in three times the time): the bound of random + 10% holds by far."""
    opts = {"curve_every": 300, "epochs": 10, "max_repeats": 2}

    def run(seed, out):
        return train_grid_policy(
            GridTrainJob(
                algo="dqn-thesis",
                seed=seed,
                out=tmp_path / out,
                train_grids=30,
                test_grids=100,
                options=opts,
                progress=False,
            )
        )

    first, second = run(5, "a"), run(5, "b")
    assert first["metrics"] == second["metrics"]
    assert first["sgd_steps"] == second["sgd_steps"] > 900
    train, _ = world.split(30, 100, 0)
    assert first["metrics"]["train"]["solved_rate"] > random_rate(world, train) + 0.1
    sidecar = json.loads((tmp_path / "a" / "policy.json").read_text())
    assert sidecar["kind"] == "dqn-thesis" and sidecar["config"]["lr"] == 0.01
    assert sidecar["config"]["hidden"] == [150, 200] and sidecar["config"]["optimizer"] == "sgd"


def test_dqn_thesis_counts_every_grid_left_unsolved_in_training(tmp_path, world):
    """With lr 0 and no exploration the network never changes and plays greedily: every epoch leaves
    unsolved exactly the training grids that the initial network fails, however often each is repeated."""
    from navtactic.grid.dqn import build_net
    from navtactic.grid.options import DqnThesisOptions

    opts = {"lr": 0.0, "epsilon_start": 0.0, "epsilon_floor": 0.0, "epochs": 3, "max_repeats": 2, "curve_every": 1000}
    summary = train_grid_policy(
        GridTrainJob(
            algo="dqn-thesis",
            seed=5,
            out=tmp_path / "still",
            train_grids=200,
            test_grids=50,
            options=opts,
            progress=False,
        )
    )
    train, _ = world.split(200, 50, 0)
    torch.manual_seed(5)  # the run's initial weights
    net = build_net(world.spec, {**DqnThesisOptions.defaults(), **opts})
    initial = evaluate(world, train, lambda obs: net(torch.as_tensor(obs)).argmax(1).numpy())
    assert 0 < initial.unsolved < 200
    assert summary["unsolved_in_training"] == 3 * initial.unsolved
    assert summary["metrics"]["train"]["unsolved"] == initial.unsolved


def test_thesis_network_shape():
    from navtactic.grid.dqn import QNet

    net = QNet(144, [150, 200])
    shapes = [tuple(p.shape) for p in net.parameters()]
    assert shapes == [(150, 144), (150,), (200, 150), (200,), (4, 200), (4,)]
    assert all(float(m.bias.detach().abs().sum()) == 0 for m in net.layers if isinstance(m, torch.nn.Linear))


@pytest.mark.slow  # four trainings, two of the thesis's DQN: about 8 s; .ci/run runs it after the suite
@pytest.mark.parametrize("algo,options", [("dqn", {**FAST, "updates": 60}), ("dqn-thesis", {"curve_every": 100})])
def test_runs_in_one_process_do_not_influence_each_other_or_the_process(tmp_path, algo, options):
    """Seed 1, then seed 2, then seed 1 again: the first and the last run are the same (same seed, same
    numbers: the metrics and every weight); the process's torch generator, thread count, denormal flushing
    and Python random state are as they were. For ``dqn`` this is also the check that a run of seed 1 with
    the options of ``dqn_run`` repeats it: the same code (play, replay, target refreshes, the test curve at
    the last update) with fewer updates on fewer grids, so that run is not trained twice."""
    import random

    from navtactic.learn.runscope import flushing_denormals

    torch.set_num_threads(2)
    before = (torch.random.get_rng_state(), torch.get_num_threads(), flushing_denormals(), random.getstate())
    runs = [
        train_grid_policy(
            GridTrainJob(
                algo=algo,
                seed=seed,
                out=tmp_path / f"{i}",
                spec=GridSpec(height=5, width=5),  # the process's state is the subject, not the task
                train_grids=300,
                test_grids=100,
                options=dict(options),
                progress=False,
            )
        )
        for i, seed in enumerate((1, 2, 1))
    ]
    after = (torch.random.get_rng_state(), torch.get_num_threads(), flushing_denormals(), random.getstate())
    assert torch.equal(before[0], after[0]) and before[1:] == after[1:]
    assert runs[0]["metrics"] == runs[2]["metrics"]
    first, last = (torch.load(tmp_path / f"{i}" / "qnet.pt", weights_only=True) for i in (0, 2))
    assert all(torch.equal(first[k], last[k]) for k in first)
    second = torch.load(tmp_path / "1" / "qnet.pt", weights_only=True)
    assert not all(torch.equal(first[k], second[k]) for k in first)


def _tiny_dnn_steps(kind: str, fit_reset: bool, steps: int = 5) -> list[torch.Tensor]:
    """The weights of a small thesis-shaped network after a few one-sample steps of ``kind``."""
    from navtactic.grid.dqn import TinyDnnFit, _optimizer, build_net
    from navtactic.grid.world import GridSpec

    torch.manual_seed(3)
    net = build_net(GridSpec(), {"hidden": [8, 6]})
    opt = TinyDnnFit(net.parameters(), kind, 0.01) if fit_reset else _optimizer(kind, net.parameters(), 0.01)
    x = torch.zeros((1, 144))
    x[0, [7, 36 + 1, 72 + 20, 108 + 15]] = 1.0
    for i in range(steps):
        out = net(x)
        target = out.detach().clone()
        target[0, i % 4] = -10.0 if i % 2 else 10.0
        opt.zero_grad()
        torch.nn.functional.mse_loss(out, target).backward()
        opt.step()
    return [p.detach().clone() for p in net.parameters()]


def test_tiny_dnn_fit_clears_the_optimiser_state_every_step():
    """tiny-dnn's fit resets the optimiser on every call: momentum becomes plain gradient descent, adagrad
    a sign step of alpha, Adam's bias-correction powers fall once per weight and bias vector."""
    from navtactic.errors import NavtacticError
    from navtactic.grid.dqn import TinyDnnFit
    from navtactic.grid.options import DqnThesisOptions

    with pytest.raises(NavtacticError, match="fit_reset takes true or false, not 1"):
        DqnThesisOptions.resolve({"fit_reset": 1}, "dqn-thesis")
    sgd = _tiny_dnn_steps("sgd", False)
    assert all(torch.equal(a, b) for a, b in zip(_tiny_dnn_steps("momentum", True), sgd, strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(_tiny_dnn_steps("momentum", False), sgd, strict=True))
    p = torch.nn.Parameter(torch.tensor([0.5, -0.2, 0.0]))
    p.grad = torch.tensor([2.0, -0.3, 0.0])
    adagrad = TinyDnnFit([p], "adagrad", 0.01)
    adagrad.step()
    assert p.detach().tolist() == pytest.approx([0.49, -0.19, 0.0], abs=1e-6)
    q = [torch.nn.Parameter(torch.ones(2)) for _ in range(3)]
    for t in q:
        t.grad = torch.tensor([1.0, -4.0])
    adam = TinyDnnFit(q, "adam", 0.001)
    adam.step()
    assert q[0].detach().tolist() == pytest.approx([1 - 0.001, 1 + 0.001], abs=1e-6)  # first call: alpha sign(g)
    assert adam.b1_t == pytest.approx(0.9**4) and adam.b2_t == pytest.approx(0.999**4)  # three calls made
    # the third vector's step uses b1_t = 0.81 * 0.9, b2_t = 0.998001 * 0.999
    b1, b2 = 0.9**3, 0.999**3
    assert 1 - q[2].detach()[0].item() == pytest.approx(0.001 * (0.1 / (1 - b1)) / (0.001 / (1 - b2)) ** 0.5, rel=1e-3)


def test_thesis_encoding_holds_each_item_only(world):
    """dqn-thesis reads the grid as thesis 3.3 encodes it: the wall layer holds the wall item, not the 20
    border cells; the network answers as one that is shown the observation without them."""
    from navtactic.grid.dqn import ItemsOnly, build_net
    from navtactic.grid.options import DqnThesisOptions
    from navtactic.grid.world import border_mask

    assert DqnThesisOptions.defaults()["border"] is False
    obs = torch.from_numpy(world.observe(np.arange(5), world.player[:5]))
    kept = ItemsOnly(world.spec)(obs)
    assert (obs[:, 36:72].sum(dim=1) == 21).all() and (kept[:, 36:72].sum(dim=1) == 1).all()
    assert torch.equal(kept[:, :36], obs[:, :36]) and torch.equal(kept[:, 72:], obs[:, 72:])
    assert int(ItemsOnly(world.spec).keep.sum()) == 144 - int(border_mask(world.spec).sum())
    torch.manual_seed(0)
    items = build_net(world.spec, {"border": False})
    torch.manual_seed(0)
    cells = build_net(world.spec, {})  # saved policies without the option keep the border inputs
    with torch.no_grad():
        assert torch.equal(items(obs), cells(kept)) and not torch.equal(items(obs), cells(obs))
