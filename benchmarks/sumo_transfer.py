"""The transfer from highway-env's corridor to SUMO: each policy's figures on the same route in both simulators,
and the gap between them with 95% intervals; writes results/sumo-transfer.md and .json.

Run from the project root, after the run of scenarios/sumo-transfer.toml:

    navtactic run scenarios/sumo-transfer.toml --workers 2 --out results/sumo-transfer/batch \\
        --reuse results/corridor-residual/batch --reuse results/tactical-learners/batch --reuse results/drt-lights/batch
    python benchmarks/sumo_transfer.py --batch results/sumo-transfer/batch
    python benchmarks/sumo_transfer.py --report-only    # rebuild the .md from the JSON

For each route (experiments ``ROUTE`` on the corridor, ``ROUTE-lights`` on the corridor with the route's traffic
lights, and ``ROUTE-sumo`` in SUMO) and policy, over its training
seeds' episodes pooled: route completion, collisions and mean speed in each simulator, each with its 95% interval,
and the gap (SUMO less the corridor) with the interval of a difference (navtactic.stats): for the two shares
(completion, collisions) Clopper-Pearson's exact binomial interval and, for their gap, Newcombe's interval of a
difference of two shares; for the speed the bootstrap. The goal: the best learned policy completes at least 95%
of the SUMO drives with at most 2% collisions, judged on the intervals (the completion's lower end at least 95%,
the collisions' upper end at most 2%). Every figure in the report comes from the JSON this command wrote, and
that from the run's rows.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

from navtactic.artifacts import measured_report, run_environment

STEM = "sumo-transfer"
FIGURES = (("route_completed", "completion", True), ("collision", "collisions", True), ("mean_speed", "speed", False))
GOAL = {"completion": 0.95, "collisions": 0.02}


def value(row: dict, key: str) -> float:
    v = row[key]
    return float(v == "True") if v in ("True", "False") else float(v)


def count(fig: dict, episodes: int) -> tuple[int, int]:
    """A share's (successes, trials) from its mean over ``episodes``."""
    return round(fig["mean"] * episodes), episodes


def measure(batch: Path, only: list[str] | None = None) -> dict:
    from navtactic.stats import binomial_ci95, ci95, ci95_difference, share_difference_ci95

    with (batch / "episodes.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    routes: dict[str, dict] = {}
    for r in rows:
        route = r["experiment"].removesuffix("-sumo").removesuffix("-lights")  # ROUTE-lights: its corridor with lights
        if r["level"] not in ("corridor", "sumo") or (only and route not in only):
            continue
        where = "sumo" if r["level"] == "sumo" else "corridor"
        routes.setdefault(route, {}).setdefault(r["policy"], {}).setdefault(where, []).append(r)
    out: dict = {"batch": str(batch), "only": only or [], "routes": {}, "environment": run_environment()}
    for route, policies in sorted(routes.items()):
        table = {}
        for policy, sims in sorted(policies.items()):
            entry: dict = {"seeds": sorted({r["train_seed"] for rs in sims.values() for r in rs})}
            for where, rs in sims.items():
                entry[where] = {"episodes": len(rs)}
                if where == "sumo":  # how each drive ended (the drive's own reason)
                    ends = Counter(r.get("end") or "?" for r in rs)
                    entry[where]["ends"] = dict(sorted(ends.items(), key=lambda kv: (-kv[1], kv[0])))
                for key, name, share in FIGURES:
                    xs = [value(r, key) for r in rs]
                    interval = binomial_ci95(int(sum(xs)), len(xs)) if share else ci95(xs)
                    entry[where][name] = {"mean": sum(xs) / len(xs), "ci": interval}
            if "corridor" in sims and "sumo" in sims:
                entry["gap"] = {}
                for key, name, share in FIGURES:
                    a = [value(r, key) for r in sims["corridor"]]
                    b = [value(r, key) for r in sims["sumo"]]
                    interval = (
                        share_difference_ci95((int(sum(a)), len(a)), (int(sum(b)), len(b)))
                        if share
                        else ci95_difference(a, b)
                    )
                    entry["gap"][name] = {"mean": sum(b) / len(b) - sum(a) / len(a), "ci": interval}
            table[policy] = entry
        out["routes"][route] = table
    return out


def exact(entry: dict) -> dict:
    """``entry`` (a policy's figures on a route) with the intervals of its shares derived from their counts: the
    exact binomial one in each simulator, Newcombe's for the gap (a JSON written before they were used holds
    bootstrap intervals there; the counts are the same)."""
    from navtactic.stats import binomial_ci95, share_difference_ci95

    out = {**entry}
    for _, name, share in FIGURES:
        if not share:
            continue
        for where in ("corridor", "sumo"):
            if where in entry:
                n = entry[where]["episodes"]
                out[where] = {
                    **out[where],
                    name: {**entry[where][name], "ci": binomial_ci95(*count(entry[where][name], n))},
                }
        if "gap" in entry:
            a = count(entry["corridor"][name], entry["corridor"]["episodes"])
            b = count(entry["sumo"][name], entry["sumo"]["episodes"])
            out["gap"] = {**out["gap"], name: {**entry["gap"][name], "ci": share_difference_ci95(a, b)}}
    return out


def cell(fig: dict | None, percent: bool) -> str:
    if fig is None:
        return "—"
    k = 100.0 if percent else 1.0
    unit = "%" if percent else ""
    lo, hi = fig["ci"]
    return f"{k * fig['mean']:.1f}{unit} [{k * lo:.1f}, {k * hi:.1f}]"


def report(data: dict) -> str:
    lines = [
        "# From highway-env's corridor to SUMO: the same policies on the same routes",
        "",
        f"Measured by `python benchmarks/sumo_transfer.py --batch {data['batch']}"
        + "".join(f" --route {r}" for r in data.get("only") or [])
        + "` from the rows of that run of "
        "`scenarios/sumo-transfer.toml`; every figure below is computed from `results/sumo-transfer.json`, which "
        f"it wrote. Machine: {data['environment']['cpus']} CPUs, Python {data['environment']['python']}.",
        "",
        "Each policy's training seeds' episodes pooled; 95% intervals in brackets: Clopper-Pearson's exact "
        "binomial interval for completion and collisions, the bootstrap for the speed. The gap is SUMO less the "
        "corridor, with Newcombe's interval of a difference of two shares (the bootstrap interval of a difference "
        "of two means for the speed). The corridor is highway-env's "
        "(the batched simulator; lane keeping drives stock highway-env), SUMO the drive of `navtactic drive "
        "--policy` along the same A* route, with the corridor's traffic placed alike (`along = 15`). A `-lights` "
        "policy is trained and measured in the corridor with the route's traffic lights (`signals = true`, "
        "experiment `ROUTE-lights`); in SUMO every policy meets SUMO's own lights.",
    ]
    best: list[tuple] = []
    for route, table in data["routes"].items():
        lines += ["", f"## {route}", ""]
        head = "| policy | seeds | simulator | episodes | completion | collisions | speed [m/s] |"
        lines += [head, "|---|---|---|---|---|---|---|"]
        for policy, e in table.items():
            e = exact(e)
            for where in ("corridor", "sumo"):
                if where not in e:
                    continue
                f = e[where]
                lines.append(
                    f"| {policy} | {len(e['seeds']) if e['seeds'] != [''] else '—'} | {where} | {f['episodes']} | "
                    f"{cell(f['completion'], True)} | {cell(f['collisions'], True)} | {cell(f['speed'], False)} |"
                )
            if "gap" in e:
                g = e["gap"]
                lines.append(
                    f"| {policy} | | **gap** | | {cell(g['completion'], True)} | {cell(g['collisions'], True)} | "
                    f"{cell(g['speed'], False)} |"
                )
            if "sumo" in e and policy not in ("idm", "lane"):
                best.append((route, policy, e["sumo"]["completion"], e["sumo"]["collisions"]))
        ended = [
            f"{policy} "
            + ", ".join(f"{n} {why}" for why, n in sorted(e["sumo"]["ends"].items(), key=lambda kv: (-kv[1], kv[0])))
            for policy, e in table.items()
            if "ends" in e.get("sumo", {})
        ]
        if ended:
            lines += ["", "How the SUMO drives ended: " + "; ".join(ended) + "."]
    lines += ["", "## The goal", ""]
    lines.append(
        f"The best learned policy completes at least {GOAL['completion']:.0%} of the SUMO drives with at most "
        f"{GOAL['collisions']:.0%} collisions, on each route, judged on the 95% intervals: the completion's lower "
        "end at least the one, the collisions' upper end at most the other:"
    )
    lines.append("")
    for route in data["routes"]:
        mine = [b for b in best if b[0] == route]
        if not mine:
            continue
        r, policy, done, hit = max(mine, key=lambda b: (b[2]["mean"] - b[3]["mean"], b[1]))
        low, high = done["ci"][0], hit["ci"][1]
        met = low >= GOAL["completion"] and high <= GOAL["collisions"]
        lines.append(
            f"- {route}: {policy}, {done['mean']:.1%} completed (lower end {low:.1%}), {hit['mean']:.1%} collisions "
            f"(upper end {high:.1%}): {'met' if met else 'not met'}."
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", default="results/sumo-transfer/batch", help="the run of sumo-transfer.toml")
    parser.add_argument("--report-only", action="store_true", help="rebuild the .md from the JSON")
    parser.add_argument("--stem", default=STEM, help="the name of the .md and .json under results/")
    parser.add_argument("--route", action="append", help="only this route's experiments (repeatable)")
    args = parser.parse_args(argv)
    batch = Path(args.batch)
    if not args.report_only and not (batch / "episodes.csv").is_file():
        print(f"error: {batch} holds no episodes.csv: run the scenario first.", file=sys.stderr)
        return 2
    print(measured_report("results", args.stem, lambda: measure(batch, args.route), report, args.report_only))
    return 0


if __name__ == "__main__":
    sys.exit(main())
