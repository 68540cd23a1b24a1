"""The thesis's single-parameter NEAT experiments (Tables 4.16-4.19) over several seeds, mean +- std.

The thesis varied one parameter at a time from its default configuration (Table 4.20's "Default"
column: MutateAddNeuronProb 0.03, ActivationA 4.9-4.9, SurvivalRate 0.2, YoungAgeFitnessBoost 1.1)
with one run each. Here every value runs with several seeds; each run has its own folder, so an
interrupted sweep goes on where it stopped (finished runs are read back, an interrupted one resumes
from its checkpoint).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from navtactic.artifacts import SIDECAR, atomic_write_json, atomic_write_text
from navtactic.errors import NavtacticError
from navtactic.grid.thesis import NEAT_SWEEPS
from navtactic.stats import mean_std

DEFAULTS = {
    "GridGenome.node_add_prob": "0.03",
    "GridGenome.response_min_value": "4.9",
    "GridGenome.response_max_value": "4.9",
    "GridGenome.response_init_mean": "4.9",
    "GridGenome.response_init_stdev": "0.0",
    "ThesisReproduction.survival_threshold": "0.2",
    "ThesisReproduction.young_age_fitness_boost": "1.1",
}


def _response(lo: float, hi: float) -> dict[str, str]:
    return {
        "GridGenome.response_min_value": str(lo),
        "GridGenome.response_max_value": str(hi),
        "GridGenome.response_init_mean": str((lo + hi) / 2),
        "GridGenome.response_init_stdev": str((hi - lo) / 4),
    }


TABLES: dict[str, dict] = {
    "4.16": {
        "name": "MutateAddNeuronProb",
        "values": [
            (v, {"GridGenome.node_add_prob": v})
            for v in ("0.01", "0.03", "0.05", "0.10", "0.30", "0.50", "0.75", "1.00")
        ],
    },
    "4.17": {
        "name": "MinActivationA-MaxActivationA",
        "values": [
            (f"{lo}-{hi}", _response(lo, hi)) for lo, hi in ((4.9, 4.9), (1.0, 4.9), (4.9, 6.0), (1.0, 6.0))
        ],
    },
    "4.18": {
        "name": "SurvivalRate",
        "values": [
            (v, {"ThesisReproduction.survival_threshold": v}) for v in ("0.1", "0.2", "0.3", "0.4", "0.5")
        ],
    },
    "4.19": {
        "name": "YoungAgeFitnessBoost",
        "values": [
            (v, {"ThesisReproduction.young_age_fitness_boost": v})
            for v in ("1.0", "1.1", "1.2", "1.3", "1.5", "2.0")
        ],
    },
}
CHECKPOINTS = (100, 250, 500, 750, 1000)
"""Generations at which the table reports the result value (the thesis's runs had 1,000)."""


def run_sweep(table: str, seeds: list[int], generations: int, out: Path, job_template) -> dict:
    """Run (or read back) every value x seed of ``table``; write ``sweep-<table>.md`` and ``.json``."""
    from navtactic.grid.job import train_grid_policy

    if table not in TABLES:
        raise NavtacticError(f"unknown table {table!r}; choose one of {', '.join(TABLES)}.")
    spec = TABLES[table]
    marks = [g for g in CHECKPOINTS if g <= generations] or [generations]
    rows = []
    for (label, override), thesis in zip(spec["values"], NEAT_SWEEPS[table], strict=True):
        results = []
        for seed in seeds:
            run_dir = out / f"{table}-{label}-seed{seed}"
            if not (run_dir / SIDECAR).is_file():
                sets = [f"{k}={v}" for k, v in {**DEFAULTS, **override}.items()]
                options = {
                    **job_template.options,
                    "generations": generations,
                    "neat_set": [*(job_template.options.get("neat_set") or []), *sets],
                }
                resume = (run_dir / "checkpoint.json").is_file()  # an interrupted run goes on
                train_grid_policy(
                    replace(job_template, seed=seed, out=run_dir, options=options, resume=resume)
                )
            results.append(_curve_marks(run_dir, marks))
        cells = {}
        for i, g in enumerate(marks):
            vals = [100 * r[i] for r in results]
            cells[g] = mean_std(vals)
        rows.append({"value": label, "thesis_1000": thesis, "by_generation": cells})
    lines = [
        f"Table {table} ({spec['name']}), `neat-thesis` result value on the test grids in %, mean ± std "
        f"(population std, thesis eq. 4.2) over seeds {', '.join(map(str, seeds))} at {generations:,} "
        f"generations; the thesis's figures (Table {table}) are one run each at 1,000 generations.",
        "",
        f"| {spec['name']} | " + " | ".join(r["value"] for r in rows) + " |",
        "|---|" + "---|" * len(rows),
    ]
    for g in marks:
        lines.append(
            f"| gen {g:,} | "
            + " | ".join(f"{r['by_generation'][g][0]:.2f} ± {r['by_generation'][g][1]:.2f}" for r in rows)
            + " |"
        )
    lines.append("| thesis, gen 1,000 | " + " | ".join(f"{r['thesis_1000']:.2f}" for r in rows) + " |")
    text = "\n".join(lines) + "\n"
    atomic_write_text(out / f"sweep-{table}.md", text)
    result = {
        "table": table,
        "seeds": seeds,
        "generations": generations,
        "rows": [
            {**r, "by_generation": {str(g): list(v) for g, v in r["by_generation"].items()}} for r in rows
        ],
    }
    atomic_write_json(out / f"sweep-{table}.json", result)
    return {**result, "markdown": text}


def _curve_marks(run_dir: Path, marks: list[int]) -> list[float]:
    from navtactic.grid.job import read_curve_csv

    rates = {int(r["grids_seen"]): r["solved_rate"] for r in read_curve_csv(run_dir / "curve.csv")}
    last = max(rates)
    return [rates[min(g, last)] for g in marks]
