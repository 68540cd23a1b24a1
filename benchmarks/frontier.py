"""The frontier that no learning reaches: IDM+MOBIL with constant corrections and re-tuned, incidents per 1,000 km
against forward speed on highway-fast, beside every learner of results/safety-at-scale.json; writes
results/frontier.md, .json, .png.

Run from the project root:

    python benchmarks/frontier.py --episodes 100000                 # every point of the default grids
    python benchmarks/frontier.py --episodes 100000 --add --tune time_wanted=1.0,politeness=0.3   # a re-tuned rule
    python benchmarks/frontier.py --episodes 100000 --add --correction 0.6    # one more point, the rest kept
    python benchmarks/frontier.py --episodes 100000 --add          # go on after an interruption: each point is
                                                                   # written when measured, and kept when met again
    python benchmarks/frontier.py --report-only                     # rebuild the .md and the plot from the JSON

Each point is IDM+MOBIL driving highway-fast in the residual mode (``residual = 1``) with one constant correction
d of its acceleration (``ConstantAction([d, 0])``: IDM+MOBIL's action plus d, clipped to the action's [-1, 1],
so d = 0.1 adds 0.5 m/s² of the +-5 m/s² range; d = 0 is IDM+MOBIL itself). The residual learners correct at most
0.5 (``residual = 0.5``): the points up to d = 0.5 are what a constant correction in their range reaches, the
others carry the frontier to lower and higher speeds. The re-tuned points (:data:`TUNINGS`, or ``--tune``) are
IDM+MOBIL with other parameters (the scenario key ``ego_idm``: its time gap, minimum gap, MOBIL's politeness and
threshold, its target speed; navtactic.highway.drivers.EGO_IDM) and no correction. Each point drives ``--episodes``
batched episodes from the evaluation seeds every policy of safety at scale drives
(navtactic.highway.evaluation.episode_seeds, block ``--seed``). A larger correction drives faster and closer. The
frontier is the points no other point beats (none is as fast or faster with fewer incidents per 1,000 km, nor faster
with as few), joined by speed. A learner lies beyond it only where its incidents per 1,000 km are below the
frontier's at its speed with the intervals apart: the upper end of the learner's interval under the lower end of the
frontier's, both read at the learner's speed (the frontier's between its two neighbouring points, geometrically in
speed; below its slowest point, that point's, since a rule as fast or faster drives with it). The learners' points
are the per-seed rows of results/safety-at-scale.json (a policy's episodes there are shared among its seeds). Every
figure in the report comes from the two JSON files.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from navtactic.artifacts import atomic_write, atomic_write_json, measured_report, run_environment
from navtactic.highway.evaluation import INCIDENTS, incidents, per_1000_km

STEM = "frontier"
SAFETY = Path("results") / "safety-at-scale.json"
BOUND = 1.0
"""The residual bound under which a correction d is added to IDM+MOBIL's action as it is."""
CORRECTIONS = (-0.75, -0.5, -0.25, -0.125, 0.0, 0.125, 0.25, 0.375, 0.5, 0.55, 0.6, 0.7, 0.8, 1.0)
"""The default grid of constant acceleration corrections, in the action's units ([-1, 1] is +-5 m/s²)."""
TUNINGS: tuple[dict[str, float], ...] = (
    {"time_wanted": 1.2},
    {"time_wanted": 1.0},
    {"time_wanted": 0.8},
    {"distance_wanted": 7.0},
    {"lane_change_min_acc_gain": 0.1},
    {"politeness": 0.3},
    {"time_wanted": 1.0, "lane_change_min_acc_gain": 0.1},
    {"time_wanted": 1.0, "distance_wanted": 7.0},
    {"time_wanted": 2.0},
)
"""The default re-tuned rules: IDM+MOBIL's parameters (``ego_idm``) away from highway-env's (time gap 1.5 s, minimum
gap 10 m, politeness 0, threshold 0.2 m/s²), each without a correction."""


def key(point: dict) -> tuple:
    """What a point is: its correction and its tuning (none for the points measured before tunings)."""
    return point["correction"], tuple(sorted((point.get("ego_idm") or {}).items()))


def label(point: dict) -> str:
    """A point's name in the tables and the plot: ``d = 0.5``, or its tuning (``time_wanted 1``)."""
    tuning = point.get("ego_idm") or {}
    if not tuning:
        return f"d = {point['correction']:g}"
    return ", ".join(f"{k} {v:g}" for k, v in sorted(tuning.items())) + (
        f", d = {point['correction']:g}" if point["correction"] else ""
    )


def parse_tune(text: str) -> dict[str, float]:
    """``--tune time_wanted=1.0,politeness=0.3`` as a tuning (checked by navtactic.highway.drivers.ego_idm)."""
    from navtactic.errors import NavtacticError
    from navtactic.highway.drivers import ego_idm

    out = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise argparse.ArgumentTypeError(f"--tune takes NAME=NUMBER pairs separated by commas, not {text!r}.")
    try:
        ego_idm({"ego_idm": out})
    except NavtacticError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return out


def efficient(points: list[dict]) -> list[dict]:
    """The points no other beats, by speed: none is as fast or faster with fewer incidents per 1,000 km, nor
    faster with as few; in order of speed."""
    rate = {id(p): incidents(p) / p["km"] for p in points}
    out = [
        p
        for p in points
        if not any(
            q is not p
            and q["mean_speed"] >= p["mean_speed"]
            and rate[id(q)] <= rate[id(p)]
            and (q["mean_speed"] > p["mean_speed"] or rate[id(q)] < rate[id(p)])
            for q in points
        )
    ]
    return sorted(out, key=lambda p: p["mean_speed"])


def drive(correction: float, episodes: int, seed: int, tuning: dict | None = None) -> dict:
    """IDM+MOBIL (re-tuned by ``tuning``, the key ``ego_idm``) with the constant ``correction`` of its acceleration
    on highway-fast: :func:`incident_counts`."""
    from navtactic.highway.drivers import ConstantAction
    from navtactic.highway.evaluation import evaluate, incident_counts

    started = time.perf_counter()
    rows, _ = evaluate(
        "highway-fast",
        ConstantAction([correction, 0.0]),
        episodes=episodes,
        seed=seed,
        overrides={"residual": BOUND, **({"ego_idm": tuning} if tuning else {})},
        simulator="batched",
    )
    out = {"correction": correction, **({"ego_idm": tuning} if tuning else {}), **incident_counts(rows)}
    return {**out, "seconds": round(time.perf_counter() - started, 1)}


def frontier_at(points: list[dict], speed: float) -> tuple[float, float, float] | None:
    """The frontier's (rate, low, high) per 1,000 km at ``speed``, between the two :func:`efficient` points around
    it: geometric in speed where both values are above 0 (the rates grow by orders of magnitude over a few m/s),
    else linear; below the slowest efficient point, that point's (a rule as fast or faster drives with its rate);
    None above the fastest (no rule that fast was measured)."""
    import math

    ordered = efficient(points)
    if ordered and speed < ordered[0]["mean_speed"]:
        return per_1000_km(incidents(ordered[0]), ordered[0]["km"])
    for a, b in zip(ordered, ordered[1:], strict=False):
        if a["mean_speed"] <= speed <= b["mean_speed"]:
            span = b["mean_speed"] - a["mean_speed"]
            w = 0.0 if span == 0 else (speed - a["mean_speed"]) / span
            ra, rb = per_1000_km(incidents(a), a["km"]), per_1000_km(incidents(b), b["km"])
            out = [
                math.exp((1 - w) * math.log(x) + w * math.log(y)) if x > 0 and y > 0 else (1 - w) * x + w * y
                for x, y in zip(ra, rb, strict=True)
            ]
            return out[0], out[1], out[2]
    return None


def verdict(points: list[dict], row: dict) -> str:
    """Where a learner's row lies against the frontier: beyond it, on it (the intervals overlap), behind it, or
    faster than every rule measured."""
    at = frontier_at(points, row["mean_speed"])
    if at is None:
        return "faster than the frontier's points"
    _, low, high = per_1000_km(incidents(row), row["km"])
    if high < at[1]:
        return "beyond"
    return "behind" if low > at[2] else "on it (the intervals overlap)"


def measure(args) -> dict:
    wanted = [(c, {}) for c in args.correction or []] + [(0.0, t) for t in args.tune or []]
    if not wanted:
        wanted = [(c, {}) for c in CORRECTIONS] + [(0.0, dict(t)) for t in TUNINGS]
    keys = [key({"correction": c, "ego_idm": t}) for c, t in wanted]
    path = Path("results") / f"{STEM}.json"
    before = json.loads(path.read_text(encoding="utf-8"))["points"] if path.is_file() and args.add else []
    kept = [p for p in before if key(p) not in keys]
    done = {  # with --add, the points wanted and already measured with these episodes and seeds are not driven again
        key(p): p for p in before if p.get("episodes") == args.episodes and p.get("seed", 0) == args.seed
    }
    command = " ".join(["python", "benchmarks/frontier.py", *args.argv])
    print(f"{len(wanted)} points, {args.episodes:,} episodes each ...", flush=True)
    points = []
    for (c, tuning), k in zip(wanted, keys, strict=True):
        name = label({"correction": c, "ego_idm": tuning})
        if k in done:
            points.append(done[k])
            print(f"{name}: measured before, kept", flush=True)
            continue
        p = {**drive(c, args.episodes, args.seed, tuning), "seed": args.seed, "command": command}
        print(f"{name}: {incidents(p)} incidents in {p['km']:,.0f} km at {p['mean_speed']:.2f} m/s", flush=True)
        points.append(p)
        if args.add:  # each point is written as it is measured, so an interrupted run goes on where it stopped
            atomic_write_json(path, _data(args, kept + points))
    return _data(args, kept + points)


def _data(args, points: list[dict]) -> dict:
    points = sorted(points, key=lambda p: (bool(p.get("ego_idm")), key(p)))
    return {
        "commands": list(dict.fromkeys(p["command"] for p in points)),
        "seed": args.seed,
        "bound": BOUND,
        "points": points,
        "environment": run_environment(),
    }


def _rate(counts: dict) -> str:
    rate, low, high = per_1000_km(incidents(counts), counts["km"])
    return f"{rate:.2f} [{low:.2f}, {high:.2f}]"


def learners(safety: dict) -> list[dict]:
    """The learners' per-seed rows of safety at scale (its baselines left out)."""
    return [r for r in safety["rows"] if r["seed"] is not None]


def report(d: dict, safety: dict) -> str:
    env = d["environment"]
    by = " and then ".join(f"`{c}`" for c in d["commands"])
    points = d["points"]
    base = next((p for p in points if key(p) == (0.0, ())), None)
    front = {id(p) for p in efficient(points)}
    lines = [
        "# The frontier of constant corrections and re-tuned rules: incidents per 1,000 km against speed on "
        "highway-fast",
        "",
        f"Measured by {by}; every figure below is computed from `results/{STEM}.json`, which "
        f"{'they' if len(d['commands']) > 1 else 'it'} wrote, and the learners' from `results/safety-at-scale.json`."
        f" Machine: {env['cpus']} CPUs, Python {env['python']}, load average {env['loadavg_1min_end']} at the end.",
        "",
        f"IDM+MOBIL in the residual mode (bound {d['bound']:g}) with a constant correction d of its acceleration in "
        "the action's units (d = 0.1 is 0.5 m/s²; d = 0 is IDM+MOBIL itself; the residual learners reach up to "
        "0.5), on the evaluation seeds of safety at scale (block "
        f"{d['seed']}), on the batched simulator; and IDM+MOBIL re-tuned (the scenario key `ego_idm`: its time gap "
        "`time_wanted` [s, highway-env's 1.5], minimum gap `distance_wanted` [m, 10], MOBIL's `politeness` [0] and "
        "threshold `lane_change_min_acc_gain` [m/s², 0.2], its target speed as a share of the limit `target_share` "
        "[1]). An incident is an episode that ends in a collision, or off the road without one; rates per 1,000 km "
        "of forward progress with Garwood's exact 95% Poisson interval. The frontier is the points no other point "
        "beats (none as fast or faster with fewer incidents per 1,000 km, nor faster with as few).",
        "",
        "| point | episodes | km | incidents | per 1,000 km [95%] | times d = 0 | "
        + " | ".join(name for _, name in INCIDENTS)
        + " | mean speed m/s | speed over d = 0 m/s | on the frontier |",
        "|---|---|---|---|---|---|" + "---|" * len(INCIDENTS) + "---|---|---|",
    ]
    for p in points:
        ratio = "—"
        if base is not None and incidents(base):
            ratio = f"{incidents(p) / p['km'] * base['km'] / incidents(base):.2f}"
        gain = "—" if base is None else f"{p['mean_speed'] - base['mean_speed']:+.2f}"
        lines.append(
            f"| {label(p)} | {p['episodes']:,} | {p['km']:,.0f} | {incidents(p)} | {_rate(p)} | {ratio} | "
            + " | ".join(str(p[k]) for k, _ in INCIDENTS)
            + f" | {p['mean_speed']:.2f} | {gain} | {'yes' if id(p) in front else 'no'} |"
        )
    rows = learners(safety)
    lines += [
        "",
        "## Each learner's seeds against the frontier",
        "",
        "A seed lies beyond the frontier where the upper end of its interval is under the lower end of the "
        "frontier's at its speed (the frontier's interval read between its two neighbouring points, geometrically in "
        "speed; below the frontier's slowest point, that point's, since a rule as fast or faster drives with it); "
        "behind it where its lower end is over the frontier's upper end.",
        "",
        "| policy | seed | km | incidents per 1,000 km [95%] | mean speed m/s | the frontier at its speed [95%] "
        "| verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        at = frontier_at(points, r["mean_speed"])
        there = "—" if at is None else f"{at[0]:.2f} [{at[1]:.2f}, {at[2]:.2f}]"
        lines.append(
            f"| {r['experiment']}/{r['policy']} | {r['seed']} | {r['km']:,.0f} | {_rate(r)} | {r['mean_speed']:.2f} | "
            f"{there} | {verdict(points, r)} |"
        )
    beyond = [r for r in rows if verdict(points, r) == "beyond"]
    lines += [
        "",
        f"Seeds beyond the frontier: {len(beyond)} of {len(rows)}"
        + (": " + ", ".join(f"{r['experiment']}/{r['policy']} seed {r['seed']}" for r in beyond) if beyond else "")
        + ".",
        "",
        f"![{STEM}.png]({STEM}.png)",
    ]
    return "\n".join(lines) + "\n"


ZOOM = ((21.5, 23.0), (0.3, 20.0))
"""The right panel's speeds [m/s] and incidents per 1,000 km: IDM+MOBIL, the residual learners and the frontier
between them."""


def plot(d: dict, safety: dict, path: Path) -> None:
    """Forward speed against incidents per 1,000 km (log scale): the frontier as a line with its intervals, each
    learner's seeds as points with theirs; on the left every point, on the right the speeds of IDM+MOBIL and the
    residual learners (:data:`ZOOM`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(14, 6))
    points = sorted(d["points"], key=lambda p: p["mean_speed"])

    def xy(rows: list[dict]) -> tuple[list, list, list]:
        rates = [per_1000_km(incidents(r), r["km"]) for r in rows]
        y = [max(r[0], 1e-3) for r in rates]
        err = [[y[i] - max(r[1], 1e-3) for i, r in enumerate(rates)], [r[2] - y[i] for i, r in enumerate(rates)]]
        return [r["mean_speed"] for r in rows], y, err

    corrected = [p for p in points if not p.get("ego_idm")]
    tuned = [p for p in points if p.get("ego_idm")]
    groups: dict[str, list[dict]] = {}
    for r in learners(safety):
        groups.setdefault(f"{r['experiment']}/{r['policy']}", []).append(r)
    for ax, zoom in zip(axes, (False, True), strict=True):
        x, y, _ = xy(efficient(points))
        ax.plot(x, y, color="black", lw=1.5, label="the frontier (no point beats these)", zorder=1)
        x, y, err = xy(corrected)
        ax.errorbar(
            x,
            y,
            yerr=err,
            color="gray",
            ls="none",
            marker="s",
            ms=4,
            capsize=2,
            label="IDM+MOBIL + constant correction",
        )
        for p, px, py in zip(corrected, x, y, strict=True):
            ax.annotate(label(p).replace(" ", ""), (px, py), textcoords="offset points", xytext=(4, -10), fontsize=7)
        if tuned:
            x, y, err = xy(tuned)
            ax.errorbar(
                x, y, yerr=err, color="black", ls="none", marker="D", ms=4, capsize=2, label="IDM+MOBIL re-tuned"
            )
            for p, px, py in zip(tuned, x, y, strict=True):
                ax.annotate(label(p), (px, py), textcoords="offset points", xytext=(4, 4), fontsize=6)
        for i, (name, rows) in enumerate(sorted(groups.items())):
            gx, gy, gerr = xy(rows)
            ax.errorbar(gx, gy, yerr=gerr, ls="none", marker="o", ms=5, capsize=2, color=f"C{i}", label=name)
        ax.set_yscale("log")
        ax.set_xlabel("mean forward speed [m/s]")
        ax.set_ylabel("incidents per 1,000 km (95% interval)")
        ax.grid(True, which="both", alpha=0.3)
        if zoom:
            ax.set_xlim(*ZOOM[0])
            ax.set_ylim(*ZOOM[1])
            ax.set_title("the speeds of IDM+MOBIL and the residual learners", fontsize=10)
        else:
            ax.set_title("highway-fast: learners' seeds against the frontier of un-learned rules", fontsize=10)
            ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=100))
    plt.close(fig)


def main() -> None:
    import sys

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0, help="the block of evaluation seeds")
    parser.add_argument("--correction", type=float, action="append", help="only this correction (repeatable)")
    parser.add_argument(
        "--tune", type=parse_tune, action="append", help="only this re-tuned rule, NAME=NUMBER,... (repeatable)"
    )
    parser.add_argument(
        "--add",
        action="store_true",
        help="keep the points the JSON holds: the others, and those asked for that were measured with these episodes",
    )
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    args.argv = sys.argv[1:]
    safety = json.loads(SAFETY.read_text(encoding="utf-8"))
    path = measured_report(Path("results"), STEM, lambda: measure(args), lambda d: report(d, safety), args.report_only)
    plot(
        json.loads((Path("results") / f"{STEM}.json").read_text(encoding="utf-8")),
        safety,
        Path("results") / f"{STEM}.png",
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
