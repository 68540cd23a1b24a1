"""The report from stored rows: figures per seed, mean ± std and interval, anchors, heat maps (synthetic rows)."""

from __future__ import annotations

import copy
import csv
import json

import pytest

from navtactic.artifacts import atomic_write_json
from navtactic.batch.cells import expand
from navtactic.batch.report import anchor_figure, build_report
from navtactic.batch.schema import parse_scenario
from navtactic.batch.store import write_cell
from navtactic.stats import binomial_ci95, ci95
from tests.conftest import assert_clean_error, run_cli

SWEPT = {
    "name": "syn",
    "experiments": {
        "g": {
            "level": "grid",
            "seeds": [0, 1],
            "policies": {
                "dqn": {
                    "algo": "dqn-thesis",
                    "options": {"hidden": [10, 10]},
                    "anchor": "thesis-4.6",
                    "sweep": {"options.hidden.0": [10, 20], "options.hidden.1": [50, 100]},
                },
                "astar": {"algo": "astar"},
            },
        }
    },
}


def grid_rows(solved: list[bool]) -> list[dict]:
    return [
        {
            "episode": i,
            "grid": i,
            "solved": s,
            "steps": 4 if s else 10,
            "optimal_steps": 3,
            "extra_steps": 1 if s else None,
        }
        for i, s in enumerate(solved)
    ]


def stored(tmp_path, rows_of) -> tuple:
    """A batch folder whose cells hold synthetic rows: ``rows_of(cell)`` gives each cell's."""
    cells = expand(parse_scenario(copy.deepcopy(SWEPT), "syn.toml"))
    out = tmp_path / "out"
    for c in cells:
        write_cell(out, c, rows_of(c), {})
    atomic_write_json(
        out / "batch.json",
        {
            "format": 1,
            "scenarios": {"syn": {}},
            "cells": [c.to_dict() for c in cells],
            "command": ["navtactic", "run", "syn.toml"],
            "versions": {},
            "machine": {},
        },
    )
    return out, cells


def read_summary(out) -> list[dict]:
    with (out / "summary.csv").open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_figures_per_seed_then_mean_std_and_interval(tmp_path):
    def rows_of(cell):
        if cell.policy == "astar":
            return grid_rows([True] * 4)
        return grid_rows([True, True] + [cell.seed == 1] * 2)  # seed 0 solves 2 of 4 grids, seed 1 all 4

    out, _ = stored(tmp_path, rows_of)
    r = build_report(out)
    summary = read_summary(out)
    value = [s for s in summary if s["policy"] == "dqn" and s["metric"] == "result_value"]
    assert len(value) == 4  # one per swept combination
    first = value[0]
    assert json.loads(first["params"]) == {"options.hidden.0": 10, "options.hidden.1": 50}
    assert float(first["mean"]) == pytest.approx(0.75) and float(first["std"]) == pytest.approx(0.25)
    # a share of episodes: Clopper-Pearson's exact interval of the seeds' 6 solved grids of 8, not a bootstrap
    low, high = binomial_ci95(6, 8)
    assert (float(first["ci_low"]), float(first["ci_high"])) == pytest.approx((low, high))
    assert first["ci_over"] == "binomial" and first["seeds"] == "2"
    # the thesis's Table 4.6 figure for H1 = 10, H2 = 50 sits beside ours
    assert float(first["anchor_mean"]) == pytest.approx(0.6528) and "4.6" in first["anchor_label"]
    optimal = [s for s in summary if s["policy"] == "dqn" and s["metric"] == "optimal_rate"][0]
    assert float(optimal["mean"]) == 0.0  # every solved grid took one step more than A*
    astar = [s for s in summary if s["policy"] == "astar" and s["metric"] == "result_value"][0]
    assert astar["ci_over"] == "binomial" and float(astar["mean"]) == 1.0
    assert (float(astar["ci_low"]), float(astar["ci_high"])) == pytest.approx((0.025**0.25, 1.0))  # 4 of 4
    # every other figure: the bootstrap of the mean over the seeds (dqn's extra steps: 1 a solved grid, each seed)
    extra = [s for s in summary if s["policy"] == "dqn" and s["metric"] == "extra_steps"][0]
    assert extra["ci_over"] == "seeds" and (float(extra["ci_low"]), float(extra["ci_high"])) == pytest.approx(
        ci95([1.0, 1.0])
    )
    assert "heatmap-syn-g-dqn.png" in r["plots"] and (out / "heatmap-syn-g-dqn.png").stat().st_size > 1000
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert "| dqn hidden.0=10 hidden.1=50 | 2 | 4 | 75.00% ± 25.00" in md and "65.28% (thesis Table 4.6" in md
    assert "![heatmap-syn-g-dqn.png](heatmap-syn-g-dqn.png)" in md


def test_report_is_a_function_of_the_stored_rows(tmp_path):
    out, _ = stored(tmp_path, lambda c: grid_rows([True, False, c.seed == 0]))
    build_report(out)
    first = (out / "summary.csv").read_text(encoding="utf-8"), (out / "summary.md").read_text(encoding="utf-8")
    build_report(out, plots=False)
    build_report(out)
    assert (
        (out / "summary.csv").read_text(encoding="utf-8"),
        (out / "summary.md").read_text(encoding="utf-8"),
    ) == first
    lines = (out / "episodes.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 1 + 3 * (4 * 2 + 1)
    assert lines[0].split(",")[:6] == ["scenario", "experiment", "level", "policy", "algo", "params"]
    assert "param:options.hidden.0" in lines[0]


def test_an_unfinished_batch_is_refused_or_reported_in_part(tmp_path):
    def rows_of(cell):  # seed 0 solves 1 of 2 grids, seed 1 both
        return grid_rows([True, cell.seed == 1])

    out, cells = stored(tmp_path, rows_of)
    build_report(out)
    full = read_summary(out)
    # the cell of one swept value's seed 1 was never committed
    gone = next(c for c in cells if c.policy == "dqn" and c.seed == 1)
    (out / "cells" / f"{gone.key}.json").unlink()
    assert_clean_error(run_cli("report", out), 2, "lacks 1 of its 9 cells")
    r = run_cli("report", out, "--partial", "--no-plots", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["missing_cells"] == 1
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert "**Partial: 1 of the batch's 9 cells are not committed yet" in md
    part = read_summary(out)
    assert len(part) == len(full)
    for a, b in zip(full, part, strict=True):
        same_group = a["policy"] == "astar" or json.loads(a["params"]) != gone.params
        if same_group:
            assert a == b
        elif a["metric"] == "result_value":  # seed 0 alone: 1 of 2 grids
            assert (a["seeds"], b["seeds"], float(b["mean"])) == ("2", "1", pytest.approx(0.5))


def test_anchors_follow_the_cell():
    def cell(options):
        return {"level": "grid", "train": {"options": options}}

    assert anchor_figure("thesis-4.6", cell({"hidden": [150, 200]}))["mean"] == pytest.approx(0.8432)
    assert anchor_figure("thesis-4.6", cell({"hidden": [150, 201]})) is None
    assert anchor_figure("thesis-4.16", cell({})) is None  # thesis.cfg's own value is not the table's default
    assert anchor_figure("thesis-4.16", cell({"neat_set": ["GridGenome.node_add_prob=0.03"]}))["mean"] == pytest.approx(
        0.4308
    )
    assert anchor_figure("thesis-4.16", cell({"neat_set": ["A.b=1", "GridGenome.node_add_prob=0.30"]}))[
        "mean"
    ] == pytest.approx(0.5868)
    assert anchor_figure("thesis-4.16", cell({"neat_set": ["GridGenome.node_add_prob=0.2"]})) is None
    assert anchor_figure("thesis-4.1.1", cell({}))["std"] == pytest.approx(0.0277)
    assert anchor_figure("thesis-4.3", cell({"optimizer": "adagrad"}))["mean"] == pytest.approx(0.1764)
    assert anchor_figure("thesis-4.3", cell({}))["mean"] == pytest.approx(0.8568)  # gradient descent
    assert anchor_figure("thesis-4.4", cell({"lr": 0.011}))["mean"] == pytest.approx(0.7956)
    assert anchor_figure("thesis-4.4", cell({"lr": 0.012})) is None
    assert anchor_figure("thesis-4.4", cell({"lr": 0.01, "optimizer": "adam"})) is None
    assert anchor_figure("thesis-4.1", cell({"epochs": 3}))["mean"] == pytest.approx(0.9692)
    assert anchor_figure("thesis-4.1", cell({}))["mean"] == pytest.approx(0.8608)  # one epoch by default
    assert anchor_figure("thesis-4.1", cell({"epochs": 6})) is None
    assert anchor_figure("thesis-4.5", cell({"hidden": [500]}))["mean"] == pytest.approx(0.8732)
    assert anchor_figure("thesis-4.5", cell({"hidden": [500, 500]})) is None
    assert anchor_figure(None, cell({})) is None


def test_thesis_sweeps_quote_the_thesis_for_every_cell():
    from pathlib import Path

    from navtactic.batch.schema import load_scenario

    root = Path(__file__).resolve().parents[2]
    cells = expand(load_scenario(root / "scenarios" / "thesis-sweeps.toml"))
    t46 = [c for c in cells if c.experiment == "table-4-6"]
    t416 = [c for c in cells if c.experiment == "table-4-16"]
    assert len(t46) == 64 and len(t416) == 8 * 3
    figures = {tuple(c.train["options"]["hidden"]): anchor_figure(c.anchor, c.to_dict())["mean"] for c in t46}
    assert figures[(10, 10)] == pytest.approx(0.4780) and figures[(1000, 1000)] == pytest.approx(0.8896)
    assert figures[(150, 200)] == pytest.approx(0.8432)  # the thesis's default, in bold in Table 4.6
    values = sorted({round(anchor_figure(c.anchor, c.to_dict())["mean"] * 100, 2) for c in t416})
    assert values == sorted([45.08, 43.08, 48.72, 58.16, 58.68, 66.28, 62.64, 57.24])
    from navtactic.grid.thesis import NEAT_SWEEPS

    for table, n, experiment in (
        ("4.17", 4, "table-4-17"),
        ("4.18", 5, "table-4-18"),
        ("4.19", 6, "table-4-19"),
        ("4.17", 4, "table-4-17-border"),
        ("4.18", 5, "table-4-18-border"),
    ):
        mine = [c for c in cells if c.experiment == experiment]
        assert len(mine) == n * 3
        figures = {round(anchor_figure(c.anchor, c.to_dict())["mean"] * 100, 2) for c in mine}
        assert figures == set(NEAT_SWEEPS[table]), experiment
    # Table 4.20's default column is one training per seed and encoding, shared by the tables of that encoding
    default = {
        "GridGenome.node_add_prob=0.03",
        "GridGenome.response_min_value=4.9",
        "GridGenome.response_max_value=4.9",
        "ThesisReproduction.survival_threshold=0.2",
        "ThesisReproduction.young_age_fitness_boost=1.1",
    }
    defaults = {
        c.experiment: c.train_key
        for c in cells
        if c.seed == 0 and default <= set(c.train["options"].get("neat_set", []))
    }
    items = {defaults.pop(f"table-4-{n}") for n in (16, 17, 18, 19)}
    assert len(items) == 1 and set(defaults) == {"table-4-17-border", "table-4-18-border"}
    assert len(set(defaults.values())) == 1 and items.isdisjoint(defaults.values())
    assert (
        anchor_figure(
            "thesis-4.17",
            {
                "level": "grid",
                "train": {
                    "options": {"neat_set": ["GridGenome.response_min_value=1.0", "GridGenome.response_max_value=5.0"]}
                },
            },
        )
        is None
    )


def test_learning_curves_are_the_seeds_curves_averaged(tmp_path):
    """curves-*.csv holds, per policy, the mean and std of its seeds' curves on common points; the plot
    is drawn from it, and policies without a curve (A*) have none."""
    from navtactic.batch.report import CURVE_POINTS, read_curve

    out, cells = stored(tmp_path, lambda c: grid_rows([True, False]))
    seeds_of = {}
    for c in cells:
        if c.train_key is None:
            continue
        d = out / "policies" / c.train_key
        d.mkdir(parents=True, exist_ok=True)
        slope = 0.01 * (1 + c.seed) * (1 + c.params["options.hidden.0"] / 10)
        with (d / "curve.csv").open("w", encoding="utf-8") as f:  # as the grid learners write it
            f.write(
                "grids_seen,solved_rate,fitness\n"
                + "".join(f"{x},{'' if x == 150 else slope * x / 10},0\n" for x in range(0, 1001 + 100 * c.seed, 50))
            )
        seeds_of.setdefault(json.dumps(c.params, sort_keys=True), []).append(slope)
    build_report(out)
    with (out / "curves-syn-g.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {r["policy"] for r in rows} == {"dqn"} and len(rows) == 4 * CURVE_POINTS
    assert {r["x_label"] for r in rows} == {"training grids seen"}
    for params, slopes in seeds_of.items():
        mine = [r for r in rows if r["params"] == params]
        assert float(mine[-1]["x"]) == 1000.0  # the shortest seed's end
        for r in mine[::17]:
            x = float(r["x"])
            expected = [100 * s * x / 10 for s in slopes]  # in percent
            assert float(r["mean"]) == pytest.approx(sum(expected) / 2, abs=1e-4)
            assert float(r["std"]) == pytest.approx(abs(expected[0] - expected[1]) / 2, abs=1e-4)
    assert (out / "curves-syn-g.png").stat().st_size > 1000
    assert "curves-syn-g.png" in (out / "summary.md").read_text(encoding="utf-8")
    # an SB3 curve (one row per training episode): the return is averaged over the last 50 episodes
    d = tmp_path / "sb3"
    d.mkdir()
    (d / "curve.json").write_text(
        json.dumps([{"steps": 10 * i, "return": float(i % 2), "collision": False} for i in range(1, 201)])
    )
    xl, yl, x, y = read_curve(d)
    assert xl == "environment steps" and "last 50" in yl and x[0] == 10 and y[0] == 1.0 and y[-1] == 0.5


def test_training_minutes_come_from_each_seeds_policy_record(tmp_path):
    """summary.md gives each trained policy's training minutes, mean ± std over its seeds, from the
    ``train_seconds`` in its policy folders; a policy without a record (A*) gets none."""
    out, cells = stored(tmp_path, lambda c: grid_rows([True]))
    for c in cells:
        if c.train_key is not None and c.params == {"options.hidden.0": 20, "options.hidden.1": 100}:
            d = out / "policies" / c.train_key
            d.mkdir(parents=True, exist_ok=True)
            atomic_write_json(d / "policy.json", {"train_seconds": 60.0 * (1 + 2 * c.seed)})  # 1 and 3 minutes
    md = build_report(out, plots=False)["markdown"]
    line = next(ln for ln in md.splitlines() if ln.startswith("Training minutes"))
    assert line.endswith(": dqn hidden.0=20 hidden.1=100 2.0 ± 1.0.")


def test_a_grid_learners_x_axis_survives_its_curve_file(tmp_path):
    """NEAT's curve runs by generation: the file keeps that name, and the report's axis says so (a curve
    by generation drawn on an axis of training grids would share a panel with the DQN's grids)."""
    from navtactic.batch.report import read_curve
    from navtactic.grid.job import read_curve_csv, write_curve_csv

    curve = [{"grids_seen": g + 1, "x_label": "generation", "solved_rate": 0.1 * g, "fitness": None} for g in range(3)]
    write_curve_csv(curve, tmp_path / "curve.csv")
    assert read_curve_csv(tmp_path / "curve.csv") == curve
    x_label, y_label, x, y = read_curve(tmp_path)
    assert (x_label, y_label, list(x), list(y)) == ("generations", "test result value [%]", [1, 2, 3], [0, 10, 20])


def test_every_seeds_figure_is_in_seeds_csv_and_the_summary_is_their_mean(tmp_path):
    """seeds.csv holds each training seed's figure (a baseline's one cell), so a reader can check any seed; the
    summary's mean is their mean, and summary.md lists the first figure seed by seed."""
    out, cells = stored(
        tmp_path, lambda c: grid_rows([True, c.seed == 1, c.seed == 1 and c.params["options.hidden.0"] == 20])
    )
    build_report(out)
    with (out / "seeds.csv").open(encoding="utf-8") as f:
        seeds = list(csv.DictReader(f))
    summary = read_summary(out)
    assert len([r for r in seeds if r["metric"] == "result_value"]) == len(cells)  # 4 x 2 seeds + the oracle
    for row in summary:
        mine = [
            float(r["value"])
            for r in seeds
            if (r["policy"], r["params"], r["metric"]) == (row["policy"], row["params"], row["metric"])
        ]
        assert len(mine) == int(row["seeds"]) and float(row["mean"]) == pytest.approx(sum(mine) / len(mine))
    one = {
        (r["seed"], r["metric"]): float(r["value"])
        for r in seeds
        if r["policy"] == "dqn" and json.loads(r["params"]) == {"options.hidden.0": 20, "options.hidden.1": 50}
    }
    assert one[("0", "result_value")] == pytest.approx(1 / 3) and one[("1", "result_value")] == pytest.approx(1.0)
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert (
        "Result value per training seed (every figure in seeds.csv): dqn hidden.0=10 hidden.1=50: 33.33% (seed 0), "
        "66.67% (seed 1)" in md
    )
