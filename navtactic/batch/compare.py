"""Two batch result folders side by side: each figure of each policy, the difference and Welch's t-test.

Policies are matched by experiment, policy name and swept values. The test runs on the per-seed
figures (the same figures summary.csv averages); where either side has one seed (a baseline), on the
episodes. p-values come from Student's t distribution with Welch-Satterthwaite degrees of freedom.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from navtactic.batch.cells import format_value, short_key
from navtactic.batch.report import METRICS, group_key, load_rows

ALPHA = 0.05


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (Numerical Recipes, betacf)."""
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-12:
            break
    return h


def incomplete_beta(a: float, b: float, x: float) -> float:
    """The regularized incomplete beta function I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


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
    p = incomplete_beta(df / 2.0, 0.5, df / (df + t * t))
    return float(t), float(min(1.0, max(0.0, p)))


def _figures(out: Path) -> dict[tuple, dict]:
    """Per (experiment, policy, params): level and, per metric, (per-seed figures, episode figures)."""
    _record, cells = load_rows(out)
    groups: dict[tuple, dict] = {}
    for cell, rows in cells:
        _scen, exp, policy, params = group_key(cell)
        g = groups.setdefault((exp, policy, params), {"level": cell["level"], "metrics": {}})
        for name, _label, value, _pct in METRICS[cell["level"]]:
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
        for name, label, _v, pct in METRICS[level]:
            if name not in fa[key]["metrics"] or name not in fb[key]["metrics"]:
                continue
            (sa, ea), (sb, eb) = fa[key]["metrics"][name], fb[key]["metrics"][name]
            over = "seeds" if len(sa) > 1 and len(sb) > 1 else "episodes"
            xa, xb = (sa, sb) if over == "seeds" else (ea, eb)
            t, p = welch(xa, xb)
            ma, mb = float(np.mean(sa)), float(np.mean(sb))
            rows.append({"experiment": exp, "policy": policy, "params": params, "metric": name, "label": label,
                         "percent": pct, "a": ma, "b": mb, "difference": mb - ma, "t": t, "p": p, "over": over,
                         "n_a": len(xa), "n_b": len(xb), "significant": p is not None and p < ALPHA})
    only_a = sorted(" ".join(k[:2]) for k in fa if k not in fb)
    only_b = sorted(" ".join(k[:2]) for k in fb if k not in fa)
    return {"a": str(a), "b": str(b), "rows": rows, "only_a": only_a, "only_b": only_b,
            "markdown": _markdown(str(a), str(b), rows, only_a, only_b)}


def _markdown(a: str, b: str, rows: list[dict], only_a: list[str], only_b: list[str]) -> str:
    lines = [f"# {b} against {a}", "",
             f"B - A for every figure of the policies in both; p: Welch's two-sided t-test over the per-seed figures "
             f"(over the episodes where a side has one seed); * where p < {ALPHA}.", "",
             "| experiment | policy | figure | A | B | B - A | p |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        scale, unit = (100, "%") if r["percent"] else (1, "")
        params = json.loads(r["params"])
        name = r["policy"] + "".join(f" {short_key(k)}={format_value(v)}" for k, v in params.items())
        p = "—" if r["p"] is None else f"{r['p']:.3g}{' *' if r['significant'] else ''}"
        lines.append(f"| {r['experiment']} | {name} | {r['label']} | {scale * r['a']:.2f}{unit} | "
                     f"{scale * r['b']:.2f}{unit} | {scale * r['difference']:+.2f}{unit} | {p} |")
    if not rows:
        lines.append("| — | no policy is in both | | | | | |")
    for side, names in (("A", only_a), ("B", only_b)):
        if names:
            lines += ["", f"Only in {side}: {', '.join(names)}."]
    return "\n".join(lines) + "\n"
