"""Two batch result folders side by side: each figure of each policy, the difference and Welch's t-test.

Policies are matched by experiment, policy name and swept values. The test runs on the per-seed
figures (the same figures summary.csv averages); where either side has one seed (a baseline), on the
episodes. p-values come from Student's t distribution (scipy's) with Welch-Satterthwaite degrees of freedom.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.stats import t as student_t

from navtactic.batch.cells import format_value, short_key
from navtactic.batch.report import group_key, load_rows, metrics

ALPHA = 0.05


def welch(a: list[float], b: list[float]) -> tuple[float | None, float | None]:
    """Welch's t statistic and two-sided p-value of ``mean(b) - mean(a)``; (None, None) with fewer than two
    values on a side; equal constant sides give p = 1, different constant sides p = 0."""
    if len(a) < 2 or len(b) < 2:
        return None, None
    xa, xb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    va, vb = xa.var(ddof=1) / len(xa), xb.var(ddof=1) / len(xb)
    diff = float(xb.mean() - xa.mean())
    if va + vb == 0:
        return None, (1.0 if diff == 0 else 0.0)
    t = diff / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (len(xa) - 1) + vb**2 / (len(xb) - 1))
    p = 2.0 * float(student_t.sf(abs(t), df))
    return float(t), float(min(1.0, max(0.0, p)))


def _figures(out: Path) -> dict[tuple, dict]:
    """Per (experiment, policy, params): level and, per metric, (per-seed figures, episode figures)."""
    _record, cells = load_rows(out)
    groups: dict[tuple, dict] = {}
    for cell, rows in cells:
        _scen, exp, policy, params = group_key(cell)
        g = groups.setdefault((exp, policy, params), {"level": cell["level"], "metrics": {}})
        for name, _label, value, _pct in metrics(cell["level"]):
            vals = [v for v in (value(r) for r in rows) if v is not None]
            if vals:
                seeds, episodes = g["metrics"].setdefault(name, ([], []))
                seeds.append(float(np.mean(vals)))
                episodes.extend(vals)
    return groups


def compare(a: str | Path, b: str | Path) -> dict:
    """Every figure of the policies found in both folders: A, B, B - A, Welch's p; and the markdown table."""
    fa, fb = _figures(Path(a)), _figures(Path(b))
    rows = []
    for key in [k for k in fa if k in fb]:
        exp, policy, params = key
        level = fa[key]["level"]
        for name, label, _v, pct in metrics(level):
            if name not in fa[key]["metrics"] or name not in fb[key]["metrics"]:
                continue
            (sa, ea), (sb, eb) = fa[key]["metrics"][name], fb[key]["metrics"][name]
            over = "seeds" if len(sa) > 1 and len(sb) > 1 else "episodes"
            xa, xb = (sa, sb) if over == "seeds" else (ea, eb)
            t, p = welch(xa, xb)
            ma, mb = float(np.mean(sa)), float(np.mean(sb))
            rows.append(
                {
                    "experiment": exp,
                    "policy": policy,
                    "params": params,
                    "metric": name,
                    "label": label,
                    "percent": pct,
                    "a": ma,
                    "b": mb,
                    "difference": mb - ma,
                    "t": t,
                    "p": p,
                    "over": over,
                    "n_a": len(xa),
                    "n_b": len(xb),
                    "significant": p is not None and p < ALPHA,
                }
            )
    only_a = sorted(" ".join(k[:2]) for k in fa if k not in fb)
    only_b = sorted(" ".join(k[:2]) for k in fb if k not in fa)
    return {
        "a": str(a),
        "b": str(b),
        "rows": rows,
        "only_a": only_a,
        "only_b": only_b,
        "markdown": _markdown(str(a), str(b), rows, only_a, only_b),
    }


def _markdown(a: str, b: str, rows: list[dict], only_a: list[str], only_b: list[str]) -> str:
    lines = [
        f"# {b} against {a}",
        "",
        f"B - A for every figure of the policies in both; p: Welch's two-sided t-test over the per-seed figures "
        f"(over the episodes where a side has one seed); * where p < {ALPHA}.",
        "",
        "| experiment | policy | figure | A | B | B - A | p |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        scale, unit = (100, "%") if r["percent"] else (1, "")
        params = json.loads(r["params"])
        name = r["policy"] + "".join(f" {short_key(k)}={format_value(v)}" for k, v in params.items())
        p = "—" if r["p"] is None else f"{r['p']:.3g}{' *' if r['significant'] else ''}"
        lines.append(
            f"| {r['experiment']} | {name} | {r['label']} | {scale * r['a']:.2f}{unit} | "
            f"{scale * r['b']:.2f}{unit} | {scale * r['difference']:+.2f}{unit} | {p} |"
        )
    if not rows:
        lines.append("| — | no policy is in both | | | | | |")
    for side, names in (("A", only_a), ("B", only_b)):
        if names:
            lines += ["", f"Only in {side}: {', '.join(names)}."]
    return "\n".join(lines) + "\n"
