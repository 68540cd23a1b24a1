"""Reports of a batch folder from its stored rows only: episodes.csv, seeds.csv, summary.csv, summary.md, PNG plots.

Per policy (and swept values) every metric is first computed per training seed from that seed's
episodes; the table gives the mean and the population standard deviation over the seeds (thesis eq.
4.2) and a 95% interval: for a share of episodes (a collision rate, a route completion: a
:class:`~navtactic.level.Share`) Clopper-Pearson's exact binomial interval over all the seeds' episodes
(navtactic.stats.binomial_ci95), which a few or no events do not shrink to nothing; for every other figure the
percentile bootstrap of the mean over the seeds (navtactic.stats.ci95). A baseline, or a policy with one
seed, has no spread over seeds: its deviation, and the bootstrap, are over its episodes.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from navtactic import registry
from navtactic.artifacts import atomic_write, atomic_write_text
from navtactic.batch.cells import format_value, short_key
from navtactic.batch.store import read_batch, read_cell
from navtactic.errors import NavtacticError
from navtactic.level import Figure, Metric, Share
from navtactic.stats import binomial_ci95, ci95

if TYPE_CHECKING:
    from matplotlib.figure import Figure as PlotFigure


def metrics(level: str) -> list[Metric]:
    """The figures a report shows for an experiment of ``level`` (the level's own, :attr:`Level.metrics`)."""
    return registry.level(level).metrics


def anchor_figure(name: str | None, cell: dict) -> Figure | None:
    """The reference figure for ``cell`` under its level's anchor ``name`` (None: no anchor, or none for this
    cell)."""
    return None if name is None else registry.level(cell["level"]).anchors[name](cell)


def is_baseline(level: str, algo: str) -> bool:
    """Whether ``algo`` of ``level`` trains nothing (a baseline or an exact router)."""
    return not registry.level(level).learner(algo).trains


SUMMARY_FIELDS = [
    "scenario",
    "experiment",
    "level",
    "policy",
    "algo",
    "params",
    "seeds",
    "episodes",
    "metric",
    "mean",
    "std",
    "ci_low",
    "ci_high",
    "ci_over",
    "anchor_mean",
    "anchor_std",
    "anchor_label",
]


# -- reading the rows -----------------------------------------------------------------------------
def rerun_command(record: dict) -> str:
    """The command that made the batch, which finishes its missing cells when run again."""
    return " ".join(record.get("command", ["navtactic", "run"]))


def load_rows(out: Path, partial: bool = False) -> tuple[dict, list[tuple[dict, list[dict]]]]:
    """The batch record and, for every cell of it in order, (cell, its rows); a cell not yet committed
    is an error naming how many are missing, or with ``partial`` left out."""
    record = read_batch(out)
    cells, missing, stored = [], 0, {}
    for cell in record["cells"]:
        if cell["key"] not in stored:
            data = read_cell(out, cell["key"])
            stored[cell["key"]] = None if data is None else data["rows"]
        rows = stored[cell["key"]]
        if rows is None:
            missing += 1
            continue
        cells.append((cell, rows))
    if missing and not partial:
        raise NavtacticError(
            f"{out} lacks {missing} of its {len(record['cells'])} cells; rerun the batch "
            f"({rerun_command(record)}) to finish them."
        )
    return record, cells


def group_key(cell: dict) -> tuple:
    return cell["scenario"], cell["experiment"], cell["policy"], json.dumps(cell["params"], sort_keys=True)


def episode_table(cells: list[tuple[dict, list[dict]]]) -> tuple[list[str], list[dict]]:
    """One row per episode with the cell's identity in front (params as JSON, and one column per swept key)."""
    param_keys: list[str] = []
    row_keys: list[str] = []
    for cell, rows in cells:
        for k in cell["params"]:
            if k not in param_keys:
                param_keys.append(k)
        for r in rows[:1]:
            for k in r:
                if k not in row_keys:
                    row_keys.append(k)
    head = [
        "scenario",
        "experiment",
        "level",
        "policy",
        "algo",
        "params",
        *(f"param:{k}" for k in param_keys),
        "train_seed",
        "cell",
    ]
    out = []
    for cell, rows in cells:
        ident = {
            "scenario": cell["scenario"],
            "experiment": cell["experiment"],
            "level": cell["level"],
            "policy": cell["policy"],
            "algo": cell["algo"],
            "params": json.dumps(cell["params"], sort_keys=True),
            **{f"param:{k}": format_value(v) for k, v in cell["params"].items()},
            "train_seed": "" if cell["seed"] is None else cell["seed"],
            "cell": cell["key"],
        }
        for r in rows:
            out.append({**ident, **{k: ("" if v is None else v) for k, v in r.items()}})
    return head + row_keys, out


def _csv(fields: list[str], rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


# -- figures --------------------------------------------------------------------------------------
def _round(x: float | None, digits: int = 6) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), digits)


def _values(rows: list[dict], value) -> list[float]:
    """A metric's values over a cell's episode rows (the rows it does not count left out)."""
    return [v for v in (value(r) for r in rows) if v is not None]


SEED_FIELDS = ["scenario", "experiment", "level", "policy", "algo", "params", "seed", "episodes", "metric", "value"]


def seed_rows(cells: list[tuple[dict, list[dict]]]) -> list[dict]:
    """One row per cell (a policy's training seed; a baseline's one cell) and metric: the mean over the cell's
    episodes, the figure :func:`summarise` takes the mean and spread of over the seeds."""
    out = []
    for cell, rows in cells:
        for name, _label, value, _pct in metrics(cell["level"]):
            vals = _values(rows, value)
            if vals:
                out.append(
                    {
                        "scenario": cell["scenario"],
                        "experiment": cell["experiment"],
                        "level": cell["level"],
                        "policy": cell["policy"],
                        "algo": cell["algo"],
                        "params": json.dumps(cell["params"], sort_keys=True),
                        "seed": "" if cell["seed"] is None else cell["seed"],
                        "episodes": len(rows),
                        "metric": name,
                        "value": _round(float(np.mean(vals))),
                    }
                )
    return out


def summarise(cells: list[tuple[dict, list[dict]]]) -> list[dict]:
    """Summary rows: one per policy (and swept values) and metric, in cell order."""
    groups: dict[tuple, list[tuple[dict, list[dict]]]] = {}
    for cell, rows in cells:
        groups.setdefault(group_key(cell), []).append((cell, rows))
    out = []
    for members in groups.values():
        first = members[0][0]
        for name, _label, value, _pct in metrics(first["level"]):
            per_seed, episodes = [], []
            for _cell, rows in members:
                vals = _values(rows, value)
                episodes.extend(vals)
                if vals:
                    per_seed.append(float(np.mean(vals)))
            if not per_seed:
                continue
            spread = "seeds" if len(per_seed) > 1 else "episodes"
            mean = float(np.mean(per_seed))
            std = float(np.std(per_seed if spread == "seeds" else episodes))
            if isinstance(value, Share):  # a share of episodes: the exact interval of all the seeds' episodes
                over = "binomial"
                low, high = binomial_ci95(int(sum(episodes)), len(episodes))
            else:
                over = spread
                low, high = ci95(per_seed if spread == "seeds" else episodes)
            fig = anchor_figure(first.get("anchor"), first)
            shown = fig if fig is not None and fig["metric"] == name else None
            out.append(
                {
                    "scenario": first["scenario"],
                    "experiment": first["experiment"],
                    "level": first["level"],
                    "policy": first["policy"],
                    "algo": first["algo"],
                    "params": json.dumps(first["params"], sort_keys=True),
                    "seeds": len(members),
                    "episodes": len(members[0][1]),
                    "metric": name,
                    "mean": _round(mean),
                    "std": _round(std),
                    "ci_low": _round(low),
                    "ci_high": _round(high),
                    "ci_over": over,
                    "anchor_mean": shown["mean"] if shown is not None else None,
                    "anchor_std": shown["std"] if shown is not None else None,
                    "anchor_label": shown["label"] if shown is not None else None,
                }
            )
    return out


def _write_png(path: Path, fig: PlotFigure) -> None:
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=100))


def _fmt(value: float | None, pct: bool) -> str:
    if value is None:
        return "—"
    return f"{100 * value:.2f}%" if pct else f"{value:.2f}"


def _fmt_interval(row: dict, pct: bool) -> str:
    scale, unit = (100, "%") if pct else (1, "")
    return (
        f"{scale * row['mean']:.2f}{unit} ± {scale * row['std']:.2f} "
        f"[{scale * row['ci_low']:.2f}, {scale * row['ci_high']:.2f}]"
    )


def _label(row: dict) -> str:
    params = json.loads(row["params"])
    return row["policy"] + "".join(f" {short_key(k)}={format_value(v)}" for k, v in params.items())


def training_minutes(out: Path, cells: list[tuple[dict, list[dict]]]) -> dict[tuple, list[float]]:
    """Per trained policy (and swept values): the minutes each of its seeds' training took, from the
    ``train_seconds`` that the learner recorded in its policy folder (a policy trained once and reused by a
    later batch keeps its own time)."""
    found: dict[tuple, dict[str, float]] = {}  # minutes by training key
    for cell, _rows in cells:
        key = cell.get("train_key")
        minutes = found.setdefault(group_key(cell), {})
        if not key or key in minutes:  # a policy shared by several cells of the group is read once
            continue
        try:
            seconds = json.loads((out / "policies" / key / "policy.json").read_text(encoding="utf-8"))["train_seconds"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        minutes[key] = float(seconds) / 60.0
    return {k: list(v.values()) for k, v in found.items() if v}


def markdown(
    record: dict,
    summary: list[dict],
    plots: list[str],
    training: dict[tuple, list[float]] | None = None,
    missing: int = 0,
    seeds: list[dict] | None = None,
) -> str:
    """summary.md: a table per experiment, the thesis's figure beside ours, the training minutes of each
    trained policy, how the batch was made; a partial report (``missing`` cells left out) says so first."""
    lines = [f"# Batch results: {', '.join(sorted(record['scenarios']))}", ""]
    if missing:
        lines += [
            f"**Partial: {missing} of the batch's {len(record['cells'])} cells are not committed yet and are "
            "left out**; a policy's seeds count only its committed cells. Rerun the batch "
            f"(`{rerun_command(record)}`) to finish them.",
            "",
        ]
    lines += [
        "Each figure is computed per training seed from its evaluation episodes; cells show the mean ± "
        "standard deviation over the training seeds (population, thesis eq. 4.2) and a 95% interval [low, high]: "
        "for a share of episodes (the figures in %, but for the share of time changing lanes) Clopper-Pearson's "
        "exact binomial interval over all the seeds' episodes, for every other figure the bootstrap interval of "
        "the mean over the seeds; where a policy has one seed (baselines), the deviation and the bootstrap are "
        "over its episodes. The thesis's figure, where a policy names one, is quoted beside ours.",
        "",
    ]
    for (scen, exp), level, rows, metrics in _experiments(summary):
        lines += [f"## {scen} / {exp} ({level})", ""]
        about = record["scenarios"].get(scen, {}).get("scenario", {}).get("experiments", {}).get(exp, {})
        if about.get("description"):  # what the experiment is for, in its scenario file's words
            lines += [about["description"], ""]
        head = ["policy", "seeds", "episodes", *(m[1] for m in metrics), "thesis"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        policies: dict[tuple, dict[str, dict]] = {}
        for r in rows:
            policies.setdefault((r["policy"], r["params"]), {})[r["metric"]] = r
        for by_metric in policies.values():
            any_row = next(iter(by_metric.values()))
            baseline = is_baseline(any_row["level"], any_row["algo"])
            cells = [_label(any_row), "—" if baseline else str(any_row["seeds"]), str(any_row["episodes"])]
            anchor = "—"
            for name, _lab, _v, pct in metrics:
                got = by_metric.get(name)
                cells.append("—" if got is None else _fmt_interval(got, pct))
                if got is not None and got["anchor_label"]:
                    std = "" if got["anchor_std"] is None else f" ± {_fmt(got['anchor_std'], pct).rstrip('%')}"
                    anchor = f"{_fmt(got['anchor_mean'], pct)}{std} ({got['anchor_label']})"
            cells.append(anchor)
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        times = [
            (_label(next(iter(by_metric.values()))), (training or {}).get((scen, exp, policy, params)))
            for (policy, params), by_metric in policies.items()
        ]
        lines += _per_seed_lines(seeds or [], scen, exp, metrics[0])
        timed = [(label, m) for label, m in times if m]
        if timed:
            lines += [
                "Training minutes per seed (mean ± std over seeds, as each learner recorded them): "
                + "; ".join(f"{label} {np.mean(m):.1f} ± {np.std(m):.1f}" for label, m in timed)
                + ".",
                "",
            ]
        for p in plots:
            if p.startswith((f"plot-{scen}-{exp}.", f"heatmap-{scen}-{exp}-", f"curves-{scen}-{exp}.")):
                lines += [f"![{p}]({p})", ""]
    lines += [
        "## How it was made",
        "",
        "```bash",
        " ".join(record.get("command", [])),
        "```",
        "",
        "Package versions: " + ", ".join(f"{k} {v}" for k, v in sorted(record.get("versions", {}).items())) + ".",
        "",
        "Machine: " + ", ".join(f"{k} {v}" for k, v in record.get("machine", {}).items()) + ".",
        "",
    ]
    return "\n".join(lines)


def _per_seed_lines(seeds: list[dict], scen: str, exp: str, metric: Metric) -> list[str]:
    """The first figure of each policy with more than one training seed, seed by seed (seeds.csv has them all)."""
    name, label, _value, pct = metric
    by_policy: dict[tuple, list[dict]] = {}
    for r in seeds:
        if (r["scenario"], r["experiment"], r["metric"]) == (scen, exp, name) and r["seed"] != "":
            by_policy.setdefault((r["policy"], r["params"]), []).append(r)
    parts = [
        f"{_label(rs[0])}: " + ", ".join(f"{_fmt(r['value'], pct)} (seed {r['seed']})" for r in rs)
        for rs in by_policy.values()
        if len(rs) > 1
    ]
    if not parts:
        return []
    return [
        f"{label[0].upper()}{label[1:]} per training seed (every figure in seeds.csv): " + "; ".join(parts) + ".",
        "",
    ]


def _experiments(summary: list[dict]) -> list[tuple[tuple[str, str], str, list[dict], list[Metric]]]:
    """The summary rows per experiment, in order: ((scenario, experiment), level, rows, the metrics shown)."""
    by_exp: dict[tuple, list[dict]] = {}
    for row in summary:
        by_exp.setdefault((row["scenario"], row["experiment"]), []).append(row)
    return [
        (key, rows[0]["level"], rows, [m for m in metrics(rows[0]["level"]) if any(r["metric"] == m[0] for r in rows)])
        for key, rows in by_exp.items()
    ]


# -- plots ----------------------------------------------------------------------------------------
def _plots(out: Path, summary: list[dict]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for (scen, exp), _level, rows, metrics in _experiments(summary):
        fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics) + 1, 3.6), squeeze=False)
        for ax, (name, label, _v, pct) in zip(axes[0], metrics, strict=True):
            rs = [r for r in rows if r["metric"] == name]
            scale = 100 if pct else 1
            means = np.array([scale * r["mean"] for r in rs])
            err = np.array(
                [[scale * (r["mean"] - r["ci_low"]) for r in rs], [scale * (r["ci_high"] - r["mean"]) for r in rs]]
            )
            x = np.arange(len(rs))
            ax.bar(x, means, yerr=np.maximum(err, 0), capsize=3, color="tab:blue", alpha=0.8)
            anchors = [(i, scale * r["anchor_mean"]) for i, r in enumerate(rs) if r["anchor_mean"] is not None]
            if anchors:
                ax.scatter(*zip(*anchors, strict=True), marker="_", s=300, color="tab:red", label="thesis", zorder=3)
                ax.legend(fontsize=7)
            ax.set_xticks(x, [_label(r) for r in rs], rotation=45, ha="right", fontsize=7)
            ax.set_title(label + (" [%]" if pct else ""), fontsize=9)
            ax.grid(axis="y", alpha=0.3)
        fig.suptitle(f"{scen} / {exp}: mean and 95% interval", fontsize=10)
        fig.tight_layout()
        name = f"plot-{scen}-{exp}.png"
        _write_png(out / name, fig)
        plt.close(fig)
        written.append(name)
        written.extend(_heatmaps(out, scen, exp, rows, metrics[0], plt))
    return written


def _heatmaps(out: Path, scen: str, exp: str, rows: list[dict], metric: Metric, plt) -> list[str]:
    """A heat map of the first metric for each policy that sweeps exactly two keys."""
    name, label, _v, pct = metric
    written = []
    by_policy: dict[str, list[dict]] = {}
    for r in rows:
        if r["metric"] == name and len(json.loads(r["params"])) == 2:
            by_policy.setdefault(r["policy"], []).append(r)
    for policy, rs in by_policy.items():
        k1, k2 = list(json.loads(rs[0]["params"]))
        v1 = list(dict.fromkeys(format_value(json.loads(r["params"])[k1]) for r in rs))
        v2 = list(dict.fromkeys(format_value(json.loads(r["params"])[k2]) for r in rs))
        grid = np.full((len(v1), len(v2)), np.nan)
        for r in rs:
            p = json.loads(r["params"])
            grid[v1.index(format_value(p[k1])), v2.index(format_value(p[k2]))] = (100 if pct else 1) * r["mean"]
        fig, ax = plt.subplots(figsize=(1 + 0.8 * len(v2), 1 + 0.6 * len(v1)))
        im = ax.imshow(grid, cmap="RdYlGn", aspect="auto")
        for i in range(len(v1)):
            for j in range(len(v2)):
                if not np.isnan(grid[i, j]):
                    ax.text(j, i, f"{grid[i, j]:.1f}", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(v2)), v2, fontsize=7)
        ax.set_yticks(range(len(v1)), v1, fontsize=7)
        ax.set_xlabel(k2)
        ax.set_ylabel(k1)
        ax.set_title(f"{policy}: {label}" + (" [%]" if pct else ""), fontsize=9)
        fig.colorbar(im, ax=ax)
        fig.tight_layout()
        fname = f"heatmap-{scen}-{exp}-{policy}.png"
        _write_png(out / fname, fig)
        plt.close(fig)
        written.append(fname)
    return written


# -- learning curves ------------------------------------------------------------------------------
CURVE_X = (("steps", "environment steps"), ("env_steps", "environment steps"), ("grids_seen", "training grids seen"))
"""The x axis of a training curve: the first of these columns that the curve has."""
CURVE_Y = (
    ("solved_rate", "test result value [%]", 100.0, 1),
    ("validation_return", "validation return", 1.0, 1),
    ("return", "training episode return (mean of the last 50)", 1.0, 50),
)
"""Its y axis: (column, label, scale, episodes averaged), the first column the curve has."""
CURVE_POINTS = 100


def read_curve(policy_dir: Path) -> tuple[str, str, np.ndarray, np.ndarray] | None:
    """A trained policy's training curve (``curve.csv`` or ``curve.json``, as its learner wrote it) as
    (x label, y label, x, y), or None where it has none. Rows without the y value are left out; a
    per-episode return is averaged over the last 50 episodes."""
    rows = None
    if (policy_dir / "curve.json").is_file():
        rows = json.loads((policy_dir / "curve.json").read_text(encoding="utf-8"))
    elif (policy_dir / "curve.csv").is_file():
        with (policy_dir / "curve.csv").open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    if not rows:
        return None
    xcol = next((c for c in CURVE_X if c[0] in rows[0]), None)
    ycol = next((c for c in CURVE_Y if c[0] in rows[0]), None)
    if xcol is None or ycol is None:
        return None
    pairs = [(float(r[xcol[0]]), float(r[ycol[0]])) for r in rows if r.get(ycol[0]) not in (None, "")]
    if not pairs:
        return None
    x, y = (np.array(v, dtype=float) for v in zip(*pairs, strict=True))
    window = ycol[3]
    if window > 1:
        c = np.cumsum(np.r_[0.0, y])
        lo = np.maximum(np.arange(len(y)) + 1 - window, 0)
        y = (c[1:] - c[lo]) / (np.arange(len(y)) + 1 - lo)
    xlabel = rows[0].get("x_label") or xcol[1]
    if xlabel == "generation":
        xlabel = "generations"
    return xlabel, ycol[1], x, ycol[2] * y


def learning_curves(out: Path, cells: list[tuple[dict, list[dict]]]) -> list[dict]:
    """Per trained policy (and swept values) with a curve: the seeds' curves on common x points (from 0 to
    the shortest seed's end, each seed's curve interpolated), their mean and standard deviation."""
    groups: dict[tuple, list[str]] = {}
    for cell, _rows in cells:
        if cell.get("train_key"):
            keys = groups.setdefault(group_key(cell), [])
            if cell["train_key"] not in keys:
                keys.append(cell["train_key"])
    found = []
    for (scen, exp, policy, params), keys in groups.items():
        curves = [c for c in (read_curve(out / "policies" / k) for k in keys) if c is not None]
        if not curves:
            continue
        end = min(float(c[2][-1]) for c in curves)
        xs = np.linspace(min(float(c[2][0]) for c in curves), end, CURVE_POINTS)
        ys = np.array([np.interp(xs, c[2], c[3]) for c in curves])
        found.append(
            {
                "scenario": scen,
                "experiment": exp,
                "policy": policy,
                "params": params,
                "x_label": curves[0][0],
                "y_label": curves[0][1],
                "seeds": len(curves),
                "x": xs,
                "mean": ys.mean(axis=0),
                "std": ys.std(axis=0),
            }
        )
    return found


def _curve_files(out: Path, curves: list[dict]) -> list[str]:
    """curves-<scenario>-<experiment>.csv and .png: one line per policy, mean ± std over its seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    by_exp: dict[tuple[str, str], list[dict]] = {}
    for c in curves:
        by_exp.setdefault((c["scenario"], c["experiment"]), []).append(c)
    for (scen, exp), cs in by_exp.items():
        rows = [
            {
                "policy": c["policy"],
                "params": c["params"],
                "seeds": c["seeds"],
                "x_label": c["x_label"],
                "y_label": c["y_label"],
                "x": _round(x),
                "mean": _round(m),
                "std": _round(sd),
            }
            for c in cs
            for x, m, sd in zip(c["x"], c["mean"], c["std"], strict=True)
        ]
        name = f"curves-{scen}-{exp}"
        atomic_write_text(out / f"{name}.csv", _csv(CURVE_FIELDS, rows))
        panels = list(dict.fromkeys((c["x_label"], c["y_label"]) for c in cs))
        fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.6), squeeze=False)
        for ax, (xl, yl) in zip(axes[0], panels, strict=True):
            for c in (c for c in cs if (c["x_label"], c["y_label"]) == (xl, yl)):
                ax.plot(c["x"], c["mean"], label=f"{_label(c)} ({c['seeds']} seeds)")
                ax.fill_between(c["x"], c["mean"] - c["std"], c["mean"] + c["std"], alpha=0.2)
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(f"{scen} / {exp}: training curves, mean ± std over seeds", fontsize=10)
        fig.tight_layout()
        _write_png(out / f"{name}.png", fig)
        plt.close(fig)
        written += [f"{name}.png"]
    return written


CURVE_FIELDS = ["policy", "params", "seeds", "x_label", "y_label", "x", "mean", "std"]


def build_report(out: str | Path, plots: bool = True, partial: bool = False) -> dict:
    """Rebuild episodes.csv, summary.csv, summary.md and the plots of ``out`` from its stored rows (with
    ``partial``, from the cells committed so far)."""
    out = Path(out)
    record, cells = load_rows(out, partial)
    missing = len(record["cells"]) - len(cells)
    fields, episodes = episode_table(cells)
    atomic_write_text(out / "episodes.csv", _csv(fields, episodes))
    summary = summarise(cells)
    atomic_write_text(out / "summary.csv", _csv(SUMMARY_FIELDS, summary))
    seeds = seed_rows(cells)
    atomic_write_text(out / "seeds.csv", _csv(SEED_FIELDS, seeds))
    written = _plots(out, summary) + _curve_files(out, learning_curves(out, cells)) if plots else []
    text = markdown(record, summary, written, training_minutes(out, cells), missing, seeds)
    atomic_write_text(out / "summary.md", text)
    return {
        "episodes": len(episodes),
        "summary_rows": len(summary),
        "plots": written,
        "missing_cells": missing,
        "markdown": text,
    }


def read_summary(out: str | Path) -> list[dict]:
    """summary.csv of a results folder, numbers as floats."""
    path = Path(out) / "summary.csv"
    if not path.is_file():
        raise NavtacticError(f"{out} holds no summary.csv; run `navtactic report {out}` first.")
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
