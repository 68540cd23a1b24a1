"""The thesis's figures that a scenario's policy can name as its anchor, quoted beside ours in summaries.

A policy's ``anchor = "thesis-4.16"`` picks one entry; its figure depends on the cell (the swept value
of Table 4.16's MutateAddNeuronProb, the hidden-layer sizes of Table 4.6). Every figure is the
thesis's test result value (share of the 2,500 test grids solved); nothing here is ours.
"""

from __future__ import annotations

from collections.abc import Callable

from navtactic.grid import thesis
from navtactic.level import Figure

_H = [10, 20, 50, 100, 150, 200, 500, 1000]
TABLE_4_6 = [
    [47.80, 43.72, 65.28, 71.12, 61.32, 65.88, 67.72, 63.52],
    [55.08, 64.20, 70.16, 71.12, 72.68, 71.76, 78.32, 69.44],
    [72.72, 69.20, 78.12, 78.36, 64.28, 80.96, 82.44, 75.96],
    [78.04, 78.36, 76.84, 83.96, 85.24, 83.04, 84.64, 86.76],
    [73.72, 76.12, 81.44, 82.96, 83.24, 84.32, 82.48, 79.20],
    [76.40, 83.12, 87.00, 79.36, 86.68, 78.32, 88.36, 85.36],
    [76.92, 86.56, 88.32, 84.44, 88.16, 85.96, 90.24, 83.68],
    [81.28, 87.24, 85.92, 87.96, 84.48, 90.84, 88.32, 88.96],
]
"""Table 4.6: test result value in % of one run (one epoch) per hidden-layer sizes H1 (rows) x H2 (columns)."""

_SWEEP_KEYS = {
    "4.16": "GridGenome.node_add_prob",
    "4.18": "ThesisReproduction.survival_threshold",
    "4.19": "ThesisReproduction.young_age_fitness_boost",
}
_SWEEP_VALUES = {
    "4.16": [0.01, 0.03, 0.05, 0.10, 0.30, 0.50, 0.75, 1.00],
    "4.18": [0.1, 0.2, 0.3, 0.4, 0.5],
    "4.19": [1.0, 1.1, 1.2, 1.3, 1.5, 2.0],
}


def _options(cell: dict) -> dict:
    return (cell.get("train") or {}).get("options", {})


def _table_4_6(cell: dict) -> Figure | None:
    hidden = _options(cell).get("hidden")
    if not isinstance(hidden, list) or len(hidden) != 2 or hidden[0] not in _H or hidden[1] not in _H:
        return None
    value = TABLE_4_6[_H.index(hidden[0])][_H.index(hidden[1])]
    return {"metric": "result_value", "mean": value / 100, "std": None, "label": "thesis Table 4.6 (one run)"}


def _neat_settings(cell: dict) -> dict[str, str]:
    """The cell's neat-python settings (``Section.key`` -> value as written)."""
    return dict(s.split("=", 1) for s in _options(cell).get("neat_set") or [])


def _neat_table(table: str) -> Callable[[dict], Figure | None]:
    def figure(cell: dict) -> Figure | None:
        setting = _neat_settings(cell).get(_SWEEP_KEYS[table])
        if setting is None:  # the shipped thesis.cfg is not Table 4.20's default column: no figure to quote
            return None
        try:
            value = float(setting)
        except ValueError:
            return None
        values = _SWEEP_VALUES[table]
        match = next((i for i, v in enumerate(values) if abs(v - value) < 1e-9), None)
        if match is None:
            return None
        return {
            "metric": "result_value",
            "mean": thesis.NEAT_SWEEPS[table][match] / 100,
            "std": None,
            "label": f"thesis Table {table} (one run, 1,000 generations)",
        }

    return figure


_RESPONSE_RANGES = [(4.9, 4.9), (1.0, 4.9), (4.9, 6.0), (1.0, 6.0)]
"""Table 4.17's MinActivationA-MaxActivationA columns (neat-python's response range), in order."""


def _table_4_17(cell: dict) -> Figure | None:
    settings = _neat_settings(cell)
    try:
        lo, hi = float(settings["GridGenome.response_min_value"]), float(settings["GridGenome.response_max_value"])
    except (KeyError, ValueError):
        return None
    match = next((i for i, (a, b) in enumerate(_RESPONSE_RANGES) if abs(a - lo) < 1e-9 and abs(b - hi) < 1e-9), None)
    if match is None:
        return None
    return {
        "metric": "result_value",
        "mean": thesis.NEAT_SWEEPS["4.17"][match] / 100,
        "std": None,
        "label": "thesis Table 4.17 (one run, 1,000 generations)",
    }


def _table_4_1(cell: dict) -> Figure | None:
    value = thesis.DQN_EPOCHS.get(_options(cell).get("epochs", 1))
    return (
        None
        if value is None
        else {"metric": "result_value", "mean": value / 100, "std": None, "label": "thesis Table 4.1 (one run)"}
    )


def _table_4_5(cell: dict) -> Figure | None:
    hidden = _options(cell).get("hidden")
    if not isinstance(hidden, list) or len(hidden) != 1 or hidden[0] not in thesis.DQN_ONE_LAYER:
        return None
    return {
        "metric": "result_value",
        "mean": thesis.DQN_ONE_LAYER[hidden[0]] / 100,
        "std": None,
        "label": "thesis Table 4.5 (one run)",
    }


def _table_4_3(cell: dict) -> Figure | None:
    value = thesis.DQN_OPTIMIZERS.get(_options(cell).get("optimizer", "sgd"))
    return (
        None
        if value is None
        else {"metric": "result_value", "mean": value / 100, "std": None, "label": "thesis Table 4.3 (one run)"}
    )


def _table_4_4(cell: dict) -> Figure | None:
    options = _options(cell)
    if options.get("optimizer", "sgd") != "sgd":
        return None
    lr = options.get("lr", 0.01)
    value = next((v for a, v in thesis.DQN_ALPHAS.items() if abs(a - lr) < 1e-12), None)
    return (
        None
        if value is None
        else {"metric": "result_value", "mean": value / 100, "std": None, "label": "thesis Table 4.4 (one run)"}
    )


def _fixed(metric: str, mean: float, std: float | None, label: str) -> Callable[[dict], Figure | None]:
    return lambda cell: {"metric": metric, "mean": mean, "std": std, "label": label}


ANCHORS: dict[str, Callable[[dict], Figure | None]] = {
    "thesis-4.1.1": _fixed(
        "result_value", thesis.DQN_DEFAULT["mean"], thesis.DQN_DEFAULT["std"], "thesis 4.1.1 (100 runs, one epoch)"
    ),
    "thesis-4.1": _table_4_1,
    "thesis-4.3": _table_4_3,
    "thesis-4.4": _table_4_4,
    "thesis-4.5": _table_4_5,
    "thesis-4.6": _table_4_6,
    "thesis-4.13": _fixed("result_value", thesis.DQN_FINAL["test"], None, "thesis Table 4.13 (R1001)"),
    "thesis-4.16": _neat_table("4.16"),
    "thesis-4.17": _table_4_17,
    "thesis-4.18": _neat_table("4.18"),
    "thesis-4.19": _neat_table("4.19"),
    "thesis-4.24": _fixed("result_value", thesis.NEAT_FINAL["test"], None, "thesis Table 4.24 (10,000 generations)"),
}
"""Anchor names a scenario may give, each a function of a cell (its dict) to the thesis's figure or None."""
