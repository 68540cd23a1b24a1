"""Whether a batch run's stock highway-env rows agree with its batched rows: the same policies, the same episode
seeds, each episode driven by both simulators; writes results/STEM.md and .json.

Run from the project root, after a `navtactic run` whose scenario evaluates its policies on the batched simulator
in one experiment and the first of the same episodes on stock highway-env in another:

    python benchmarks/stock_agreement.py --batch runs/tactical-learners --stem tactical-learners/agreement \\
        --pair highway-fast:stock --pair residual:stock
    python benchmarks/stock_agreement.py --stem tactical-learners/agreement --report-only

Each stock row is paired with the batched row of the same policy, training seed and episode (the episode
seeds are the same in both experiments). A pair agrees when the episode ends the same way (collision, off road,
time limit, route completed) and its mean forward speed differs by less than 0.01 m/s; the batched simulator
is bit-identical to stock highway-env (results/highway-batched.md), so a pair that does not agree comes from
the policy's own arithmetic (its network evaluated in a batch and alone, float32 kernels that differ in their
last bits) steering the same drive apart. Beside each policy's agreement: its collision rate and mean speed
over the same episodes in both simulators. Every figure in the report comes from the JSON this command wrote.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from navtactic.artifacts import measured_report, run_environment

ENDS = ("collision", "offroad", "time_limit", "route_completed")
SPEED = 0.01
"""[m/s] Mean speeds closer than this agree."""
STEM = "tactical-learners/agreement"
"""The report's default name under results/."""


def share(twins: list[tuple[dict, dict]], side: int, key: str) -> float:
    """The share of the pairs whose row on ``side`` (0 batched, 1 stock) has ``key`` true."""
    return sum(t[side][key] == "True" for t in twins) / len(twins)


def speed(twins: list[tuple[dict, dict]], side: int) -> float:
    return sum(float(t[side]["mean_speed"]) for t in twins) / len(twins)


def measure(batch: Path, pairs: list[tuple[str, str]]) -> dict:
    with (batch / "episodes.csv").open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    by = {(r["experiment"], r["policy"], r["train_seed"], int(r["episode"])): r for r in rows}
    out: dict = {
        "batch": str(batch),
        "pairs": [list(p) for p in pairs],
        "policies": [],
        "environment": run_environment(),
    }
    for batched, stock in pairs:
        policies = sorted({(r["policy"], r["train_seed"]) for r in rows if r["experiment"] == stock})
        for policy, seed in policies:
            mine = [r for r in rows if (r["experiment"], r["policy"], r["train_seed"]) == (stock, policy, seed)]
            twins = [(by.get((batched, policy, seed, int(r["episode"]))), r) for r in mine]
            twins = [(b, s) for b, s in twins if b is not None]
            if not twins:
                continue
            same = [
                all(b[k] == s[k] for k in ENDS) and abs(float(b["mean_speed"]) - float(s["mean_speed"])) < SPEED
                for b, s in twins
            ]

            out["policies"].append(
                {
                    "batched": batched,
                    "stock": stock,
                    "policy": policy,
                    "seed": seed,
                    "episodes": len(twins),
                    "agree": sum(same),
                    "collision_batched": share(twins, 0, "collision"),
                    "collision_stock": share(twins, 1, "collision"),
                    "speed_batched": speed(twins, 0),
                    "speed_stock": speed(twins, 1),
                }
            )
    return out


def report(data: dict) -> str:
    lines = [
        "# Stock highway-env against the batched simulator, episode by episode",
        "",
        f"Measured by `python benchmarks/stock_agreement.py --batch {data['batch']} "
        + " ".join(f"--pair {a}:{b}" for a, b in data["pairs"])
        + (f" --stem {data['stem']}" if data.get("stem", STEM) != STEM else "")
        + "` from that run's rows; every figure below is computed from the JSON it wrote.",
        "",
        "A pair agrees when the episode ends the same way in both simulators (collision, off road, time limit, "
        f"route completed) and its mean forward speed differs by less than {SPEED} m/s.",
        "",
        "| policy | seed | episodes | agree | collisions batched / stock | speed batched / stock [m/s] |",
        "|---|---|---|---|---|---|",
    ]
    total = agree = 0
    for p in data["policies"]:
        total, agree = total + p["episodes"], agree + p["agree"]
        lines.append(
            f"| {p['batched']}/{p['policy']} | {p['seed'] or '—'} | {p['episodes']} | {p['agree']} | "
            f"{p['collision_batched']:.0%} / {p['collision_stock']:.0%} | "
            f"{p['speed_batched']:.2f} / {p['speed_stock']:.2f} |"
        )
    if total:
        lines += ["", f"All policies: {agree} of {total} episodes agree ({agree / total:.1%})."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", default="runs/tactical-learners", help="a `navtactic run` results folder")
    parser.add_argument("--pair", action="append", default=[], help="BATCHED:STOCK, two experiments of the run")
    parser.add_argument("--stem", default=STEM, help="the report's name under results/")
    parser.add_argument("--report-only", action="store_true", help="rebuild the .md from the JSON")
    args = parser.parse_args(argv)
    pairs = [tuple(p.split(":", 1)) for p in args.pair]
    if not args.report_only:
        if not pairs or any(len(p) != 2 or not all(p) for p in pairs):
            print("error: name the experiments to compare as --pair BATCHED:STOCK.", file=sys.stderr)
            return 2
        if not (Path(args.batch) / "episodes.csv").is_file():
            print(f"error: {args.batch} holds no episodes.csv: run the scenario first.", file=sys.stderr)
            return 2

    def measured() -> dict:
        return {**measure(Path(args.batch), pairs), "stem": args.stem}

    print(measured_report("results", args.stem, measured, report, args.report_only))
    return 0


if __name__ == "__main__":
    sys.exit(main())
