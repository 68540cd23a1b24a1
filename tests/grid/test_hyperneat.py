"""HyperNEAT on the grid: the substrate's weights for hand-built CPPNs, training, resume, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.grid.hyperneat import MAX_WEIGHT, MOVES, Substrate, express
from navtactic.grid.job import GridTrainJob
from navtactic.grid.level import evaluate_policy_dir, train_grid_policy
from navtactic.grid.neat_rollout import Encoding
from navtactic.grid.world import GridWorld
from navtactic.learn.neat.evaluator import compile_parts
from tests.conftest import assert_clean_error, run_cli

X1, Y1, X2, Y2, ONE = (-1, -2, -3, -4, -5)  # the CPPN's input keys


DX, DY, DIST, ONE_OFFSET = (-5, -6, -7, -8)  # the offset query's further keys and its constant


def cppn(outputs: list[list[tuple[int, float]]], bias: list[float] | None = None, inputs: int = 5):
    """A CPPN whose output k is the identity of ``bias[k] + sum of weight * input`` over ``outputs[k]``."""
    bias = bias or [0.0] * len(outputs)
    nodes = {k: (bias[k], 1.0, "identity", "sum") for k in range(len(outputs))}
    links = [(i, k, w) for k, terms in enumerate(outputs) for i, w in terms]
    return compile_parts(inputs, list(range(len(outputs))), nodes, links)


def test_express_cuts_below_the_threshold_and_scales_to_the_largest_weight():
    assert express(np.array([0.0, 0.2, -0.2, 0.6, -1.0, 1.0])).tolist() == [0.0, 0.0, 0.0, 2.5, -MAX_WEIGHT, MAX_WEIGHT]


def test_ego_substrate_paints_known_weights(world):
    # each move neuron sits at the direction its action moves the player (x: columns, y: rows)
    assert [int(dy) * world.spec.width + int(dx) for dx, dy in MOVES] == world.deltas.tolist()
    sub = Substrate.of(Encoding(world, "ego"), query="ends")
    assert sub.layers == ("wall", "minus", "plus") and sub.cppn_outputs == 4 and len(sub.inputs) == 144
    # wall links: the target's x (right +5, left -5, up/down none); minus links: 0.5 everywhere;
    # plus links: none; biases: half the target's x (left -1.875, right 1.875)
    painter = cppn([[(X2, 1.0)], [(ONE, 0.5)], [], [(X2, 0.5)]])
    nodes, src, dst, w = sub.paint(painter)
    assert [nodes[k][0] for k in range(4)] == [0.0, 0.0, -1.875, 1.875]
    assert all(nodes[k][2] == "identity" for k in range(4))
    got = {(int(a), int(b)): float(x) for a, b, x in zip(src, dst, w, strict=True)}
    expected = {}
    for i, (layer, _x, _y) in enumerate(sub.inputs):
        for m, (mx, _my) in enumerate(MOVES):
            raw = (mx, 0.5, 0.0)[int(layer)]
            if abs(raw) > 0.2:
                expected[(-i - 1, m)] = float(express(np.array([raw]))[0])
    assert got == expected and len(got) == 48 * 2 + 48 * 4
    # a wall directly right of the player (offset (0, 1): x = 1/3) sits where the encoding puts it
    reach = Encoding.EGO_REACH
    window = [(dr, dc) for dr in range(-reach, reach + 1) for dc in range(-reach, reach + 1) if (dr, dc) != (0, 0)]
    k = window.index((0, 1))
    assert sub.inputs[k].tolist() == [0.0, 1 / 3, 0.0]
    # the painted network plays: its outputs are the biases plus the active inputs' weights
    net, links = sub.network(painter)
    assert links == len(got)
    x = np.zeros((1, 144))
    x[0, k] = 1.0
    x[0, 48 + 5] = 1.0  # a minus somewhere in the window
    assert net.activate(x)[0].tolist() == pytest.approx([1.875, 1.875, -MAX_WEIGHT, MAX_WEIGHT + 2 * 1.875])


def test_offset_query_and_threshold_paint_known_weights(world):
    sub = Substrate.of(Encoding(world, "ego"), query="offset", threshold=0.5)
    assert sub.cppn_inputs == 8
    # wall links: the link's x offset, minus links: its length / 4, plus links: its y offset; biases (queried
    # from (0, 0), one unit from every move neuron): 0.6 + 0.1 * 1
    painter = cppn([[(DX, 1.0)], [(DIST, 0.25)], [(DY, 1.0)], [(ONE_OFFSET, 0.6), (DIST, 0.1)]], inputs=8)
    nodes, src, dst, w = sub.paint(painter)
    assert [nodes[k][0] for k in range(4)] == pytest.approx([(0.7 - 0.5) / 0.5 * MAX_WEIGHT] * 4)
    got = {(int(a), int(b)): float(x) for a, b, x in zip(src, dst, w, strict=True)}
    expected = {}
    for i, (layer, x, y) in enumerate(sub.inputs):
        for m, (mx, my) in enumerate(MOVES):
            dx, dy = mx - x, my - y
            raw = (dx, np.hypot(dx, dy) / 4, dy)[int(layer)]
            if abs(raw) > 0.5:
                expected[(-i - 1, m)] = (abs(raw) - 0.5) / 0.5 * MAX_WEIGHT * np.sign(raw)
    assert got.keys() == expected.keys() and got == pytest.approx(expected)
    # 0.5 cuts links that 0.2 keeps: the same CPPN at PUREPLES's threshold expresses more
    assert len(Substrate.of(Encoding(world, "ego"), query="offset").paint(painter)[1]) > len(got)


def test_hidden_sheet_and_the_thesis_layout(world):
    sub = Substrate.of(Encoding(world, "thesis"), hidden=3, activation="relu", query="ends")
    assert sub.layers == ("player", "wall", "minus", "plus") and sub.cppn_outputs == 6
    assert sub.hidden.tolist() == [[x, y] for y in (-1.0, 0.0, 1.0) for x in (-1.0, 0.0, 1.0)]
    s = world.spec
    cell = 2 * s.width + 5  # row 2, column 5: x = 1, y = 2 / 5 * 2 - 1
    assert sub.inputs[3 * s.cells + cell].tolist() == pytest.approx([3.0, 1.0, -0.2])
    # only the plus layer reaches the hidden sheet (weight = the hidden neuron's y), the sheet reaches the
    # moves with 1 (all), no biases
    nodes, src, dst, w = sub.paint(cppn([[], [], [], [(Y2, 1.0)], [(ONE, 1.0)], []]))
    assert sorted(nodes) == list(range(13)) and nodes[4][2] == "relu" and nodes[0][2] == "identity"
    into_hidden = [(a, b, x) for a, b, x in zip(src, dst, w, strict=True) if b >= 4]
    assert {-a - 1 for a, _, _ in into_hidden} == set(range(3 * s.cells, 4 * s.cells))
    assert {(b, x) for _, b, x in into_hidden} == {
        (4 + h, y * MAX_WEIGHT) for h, (_x, y) in enumerate(sub.hidden) if y != 0
    }
    out = [(a, b, x) for a, b, x in zip(src, dst, w, strict=True) if b < 4]
    assert len(out) == 9 * 4 and {x for *_, x in out} == {MAX_WEIGHT}


def test_training_saves_the_painted_network_and_resumes_as_uninterrupted(tmp_path):
    opts = {"workers": 1, "checkpoint_every": 2, "neat_set": ["NEAT.pop_size=20"], "train_sample": 100}

    def job(out, generations, resume=False):
        return GridTrainJob(
            algo="hyperneat",
            seed=4,
            out=out,
            train_grids=300,
            test_grids=100,
            progress=False,
            resume=resume,
            options={**opts, "generations": generations},
        )

    whole = train_grid_policy(job(tmp_path / "whole", 6))
    train_grid_policy(job(tmp_path / "split", 4))
    resumed = train_grid_policy(job(tmp_path / "split", 6, resume=True))
    assert resumed["resumed"] and resumed["generations"] == 6
    assert resumed["metrics"] == whole["metrics"]
    genome = json.loads((tmp_path / "whole" / "genome.json").read_text())
    assert genome == json.loads((tmp_path / "split" / "genome.json").read_text())
    cppn_file = json.loads((tmp_path / "whole" / "cppn.json").read_text())
    assert cppn_file["num_inputs"] == 8 and {n["key"] for n in cppn_file["nodes"]} >= {0, 1, 2, 3}
    assert genome["num_inputs"] == 144 and all(c["in"] >= -144 for c in genome["connections"])
    # the saved policy plays the training's figures
    metrics, _ = evaluate_policy_dir(tmp_path / "whole", "test")
    assert metrics.to_dict() == whole["metrics"]["test"]


def test_bad_substrate_and_cppn_config_are_one_sentence(tmp_path):
    with pytest.raises(NavtacticError, match="substrate_hidden"):
        Substrate.of(Encoding(GridWorld(), "ego"), hidden=12)
    r = run_cli(
        "grid",
        "train",
        "--algo",
        "hyperneat",
        "--out",
        tmp_path / "a",
        "--generations",
        "1",
        "--train-grids",
        "50",
        "--test-grids",
        "10",
        "--set",
        "substrate_hidden=12",
        "--no-progress",
    )
    assert_clean_error(r, 2, "substrate_hidden")
    cfg = tmp_path / "cppn.cfg"
    from navtactic.grid.neat import grid_config_path

    cfg.write_text(
        grid_config_path("hyperneat.cfg").read_text().replace("num_inputs            = 8", "num_inputs            = 4")
    )
    r = run_cli(
        "grid",
        "train",
        "--algo",
        "hyperneat",
        "--out",
        tmp_path / "b",
        "--generations",
        "1",
        "--train-grids",
        "50",
        "--test-grids",
        "10",
        "--neat-config",
        cfg,
        "--no-progress",
    )
    assert_clean_error(r, 2, "4 inputs", "needs 8 inputs")
    r = run_cli(
        "grid",
        "train",
        "--algo",
        "hyperneat",
        "--out",
        tmp_path / "c",
        "--generations",
        "1",
        "--train-grids",
        "50",
        "--test-grids",
        "10",
        "--set",
        "cppn_query=ends",
        "--neat-config",
        grid_config_path("hyperneat.cfg"),
        "--no-progress",
    )
    assert_clean_error(r, 2, "8 inputs", "needs 5 inputs")
    for setting, words in (
        ("cppn_query=dist", "cppn_query takes one of ends, offset, not 'dist'"),
        ("express_threshold=1", "express_threshold"),
    ):
        r = run_cli(
            "grid",
            "train",
            "--algo",
            "hyperneat",
            "--out",
            tmp_path / "d",
            "--generations",
            "1",
            "--train-grids",
            "50",
            "--test-grids",
            "10",
            "--set",
            setting,
            "--no-progress",
        )
        assert_clean_error(r, 2, words)
    assert not (tmp_path / "d").exists() or not any((tmp_path / "d").iterdir())
