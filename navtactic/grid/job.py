"""Training a grid policy end to end: split, train, save, evaluate, plot — the same for every learner."""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navtactic.artifacts import SIDECAR, atomic_write, atomic_write_text, write_sidecar
from navtactic.errors import NavtacticError
from navtactic.grid.metrics import GridMetrics, evaluate
from navtactic.grid.thesis import final_result
from navtactic.grid.world import GridSpec, GridWorld, shared_world
from navtactic.learn.policy import Policy
from navtactic.seeding import check_seed

Trainer = Callable[["GridTrainJob", GridWorld, np.ndarray, np.ndarray], tuple[Policy, dict]]
"""A grid learner's trainer: (job, world, training grids, test grids) -> (policy, info with its curve)."""


@dataclass
class GridTrainJob:
    """Everything a grid learner needs: the task, the split, the seed, the folder and its options."""

    algo: str
    seed: int
    out: Path
    spec: GridSpec = field(default_factory=GridSpec)
    train_grids: int = 7500
    test_grids: int = 2500
    split_seed: int = 0
    options: dict = field(default_factory=dict)
    """Learner options given by the user; a learner rejects the ones it does not know."""
    progress: bool = True
    resume: bool = False

    def split_config(self) -> dict:
        return {"train_grids": self.train_grids, "test_grids": self.test_grids, "split_seed": self.split_seed}


def check_out_dir(out: Path, resume: bool) -> None:
    """Refuse to write into a folder that holds something other than a navtactic run."""
    if out.exists() and not out.is_dir():
        raise NavtacticError(f"output path {out} exists and is not a directory.")
    if out.is_dir() and any(out.iterdir()) and not (out / SIDECAR).exists() and not resume:
        raise NavtacticError(
            f"output directory {out} is not empty and holds no navtactic policy; choose another --out."
        )


def split_of(world: GridWorld, config: dict) -> tuple[np.ndarray, np.ndarray]:
    return world.split(config["train_grids"], config["test_grids"], config["split_seed"])


def grid_sets(world: GridWorld, split: dict, name: str) -> np.ndarray:
    """Indices of the named grid set: 'train', 'test' or 'all'."""
    if name == "all":
        return np.arange(len(world))
    train, test = split_of(world, split)
    if name == "train":
        return train
    if name == "test":
        return test
    raise NavtacticError(f"unknown split {name!r}; choose test, train or all.")


def plot_curve(curve: list[dict], path: Path, title: str, reference: tuple[float, str] | None = None) -> None:
    """Result value (and MSE or fitness where present) over training, like thesis Figures 4.1 and 4.3;
    ``reference`` (value, label) is drawn as a dashed line (the thesis's final result)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [row["grids_seen"] for row in curve]
    fig, ax = plt.subplots(figsize=(7, 4))
    tested = [
        (xi, 100 * row["solved_rate"]) for xi, row in zip(x, curve, strict=True) if row["solved_rate"] is not None
    ]
    if tested:
        ax.plot(*zip(*tested, strict=True), color="tab:blue", label="result value (test)")
    if reference is not None:
        ax.axhline(
            100 * reference[0],
            color="tab:gray",
            linestyle="--",
            linewidth=1,
            label=f"{reference[1]}: {100 * reference[0]:.2f}%",
        )
    ax.set_xlabel(curve[0].get("x_label", "training grids seen") if curve else "")
    ax.set_ylabel("result value in %")
    ax.set_ylim(0, 100)
    second = next((k for k in ("mse", "loss", "fitness") if curve and k in curve[0]), None)
    if second:
        ax2 = ax.twinx()
        ax2.plot(x, [row[second] for row in curve], color="tab:red", alpha=0.7, label=second)
        ax2.set_ylabel(second)
        ax2.legend(loc="lower right")
    ax.legend(loc="lower left")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)


def write_curve_csv(curve: list[dict], path: Path) -> None:
    """The curve as CSV, its x axis's name (``x_label``) included; a missing figure, such as no test grids,
    is an empty cell."""
    if not curve:
        return
    keys = sorted({k for row in curve for k in row})
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(curve)
    atomic_write_text(path, buf.getvalue())


def read_curve_csv(path: Path) -> list[dict]:
    """A curve written by :func:`write_curve_csv`: numbers as floats, empty cells as None, names as text."""
    with Path(path).open(newline="", encoding="utf-8") as f:
        return [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _cell(text: str) -> float | str | None:
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        return text


def first_reached(curve: list[dict], level: float) -> dict | None:
    """The first curve row whose test result value reaches ``level`` (a reference figure), or None."""
    return next((row for row in curve if row["solved_rate"] is not None and row["solved_rate"] >= level), None)


def train_with(job: GridTrainJob, trainer: Trainer) -> tuple[Policy, dict]:
    """Train with ``trainer`` (the learner ``job.algo``'s), save the policy into ``job.out`` with its sidecar,
    curve and plot; return the policy and the summary (with the Table 4.13 figures on train, test and all)."""
    check_seed(job.seed, "seed")
    check_out_dir(job.out, job.resume)
    world = shared_world(job.spec)
    train, test = world.split(job.train_grids, job.test_grids, job.split_seed)
    start = time.perf_counter()
    policy, info = trainer(job, world, train, test)
    train_seconds = info.pop("train_seconds", time.perf_counter() - start)
    curve = info.pop("curve", [])
    metrics = {
        name: evaluate(world, idx, policy.act).to_dict()
        for name, idx in (("train", train), ("test", test), ("all", np.arange(len(world))))
    }
    job.out.mkdir(parents=True, exist_ok=True)
    policy.save(job.out)
    write_curve_csv(curve, job.out / "curve.csv")
    if curve:
        plot_curve(curve, job.out / "training.png", f"{job.algo}, seed {job.seed}", final_result(job.algo))
    summary = {
        "algo": job.algo,
        "seed": job.seed,
        "out": str(job.out),
        "train_seconds": round(train_seconds, 3),
        **info,
        "metrics": metrics,
    }
    write_sidecar(
        job.out,
        kind=policy.kind,
        config=policy_config(policy),
        seed=job.seed,
        metrics=metrics,
        extra={
            "level": "grid",
            "grid_spec": job.spec.to_dict(),
            "split": job.split_config(),
            "train_seconds": summary["train_seconds"],
            "info": info,
        },
    )
    return policy, summary


def policy_config(policy: Policy) -> dict:
    return dict(getattr(policy, "config", {}))


def evaluate_saved(policy: Policy, sidecar: dict, split: str) -> GridMetrics:
    """A saved grid policy's Table 4.13 figures on the named grid set of the task and split it was trained on."""
    spec = GridSpec.from_dict(sidecar["grid_spec"])
    world = shared_world(spec)
    grids = grid_sets(world, sidecar.get("split", {"train_grids": 7500, "test_grids": 2500, "split_seed": 0}), split)
    return evaluate(world, grids, policy.act)


__all__ = ["GridTrainJob", "train_with", "evaluate_saved", "grid_sets"]
