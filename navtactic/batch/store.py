"""The results folder of a batch: its record, one file per committed cell, the trained policies.

Layout of an output folder::

    DIR/batch.json            the scenarios it holds (a folder holds one set of scenarios), their cells, the command
    DIR/policies/<train key>/ a trained policy (its own folder and sidecar, plus batch-train.json: the inputs)
    DIR/cells/<cell key>.json one cell's evaluation rows with a checksum, written atomically
    DIR/episodes.csv          every row of every cell of the scenarios, in cell order
    DIR/summary.csv, summary.md, seeds.csv, *.png   the report (navtactic.batch.report)

A cell's file is written only when it is complete, so after a crash (even ``kill -9``) rerunning the same
command finishes only what is missing; a file that does not parse or whose checksum fails is redone, never read.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from pathlib import Path

from navtactic.artifacts import atomic_write_json
from navtactic.batch.cells import Cell, training_identity
from navtactic.errors import NavtacticError

FORMAT = 1
BATCH = "batch.json"
TRAINED = "batch-train.json"


def machine() -> dict:
    """What ran the batch: platform, processor and CPU count (no host name)."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "machine": platform.machine(), "cpu": cpu, "cpus": os.cpu_count()}


def check_out_dir(out: Path, names: list[str], only: list[str] | None = None) -> dict | None:
    """The folder's batch.json when it holds these scenarios, narrowed to the same experiments (None: a new
    or empty folder); any other folder is refused before anything is written."""
    if out.exists() and not out.is_dir():
        raise NavtacticError(f"output path {out} exists and is not a folder.")
    if not out.is_dir() or not any(out.iterdir()):
        return None
    path = out / BATCH
    if not path.is_file():
        raise NavtacticError(f"output folder {out} is not empty and holds no batch run; choose another --out.")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        held = sorted(data["scenarios"])
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError):
        raise NavtacticError(f"{path} is not a batch record of navtactic; choose another --out.") from None
    if held != sorted(names):
        raise NavtacticError(
            f"output folder {out} holds the results of scenario(s) {', '.join(held)}, not "
            f"{', '.join(sorted(names))}; choose another --out."
        )
    if data.get("only") != (sorted(only) if only else None):
        was = ", ".join(data["only"]) if data.get("only") else "every experiment"
        raise NavtacticError(
            f"output folder {out} holds {was} of {', '.join(held)}, not "
            f"{', '.join(sorted(only)) if only else 'every experiment'}; choose another --out."
        )
    return data


def check_reuse_dir(path: Path, out: Path, what: str = "--reuse") -> Path:
    """A results folder to copy trained policies from (``--reuse``, or ``what`` names where it was given),
    resolved; anything else is refused."""
    if not (path / BATCH).is_file():
        raise NavtacticError(f"{what} {path} is not a results folder of navtactic run (it holds no {BATCH}).")
    if path.resolve() == out.resolve():
        raise NavtacticError(f"{what} {path} is the output folder itself.")
    return path.resolve()


def write_batch(out: Path, record: dict) -> Path:
    """The folder's batch record (``batch.json``): the scenarios, their cells, the command, versions, machine."""
    return atomic_write_json(out / BATCH, {"format": FORMAT, **record})


def checksum(cell: dict, rows: list) -> str:
    text = json.dumps({"cell": cell, "rows": rows}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def cell_path(out: Path, key: str) -> Path:
    return out / "cells" / f"{key}.json"


def read_cell(out: Path, key: str) -> dict | None:
    """A committed cell file (``{"cell", "rows", ...}``), or None when it is missing, partial or corrupt."""
    path = cell_path(out, key)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if (
            data.get("format") != FORMAT
            or data["cell"]["key"] != key
            or data["sha256"] != checksum(data["cell"], data["rows"])
        ):
            return None
        return data
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, AttributeError):
        return None


def write_cell(out: Path, cell: Cell, rows: list[dict], seconds: dict) -> Path:
    c = cell.to_dict()
    return atomic_write_json(
        cell_path(out, cell.key),
        {"format": FORMAT, "cell": c, "rows": rows, "seconds": seconds, "sha256": checksum(c, rows)},
    )


def policy_path(out: Path, train_key: str) -> Path:
    """Where the batch keeps the policy trained under ``train_key``."""
    return out / "policies" / train_key


def policy_ready(directory: Path, train: dict) -> bool:
    """Whether ``directory`` holds a finished training of the same identity as ``train``."""
    try:
        stored = json.loads((directory / TRAINED).read_text(encoding="utf-8")).get("train")
        return isinstance(stored, dict) and training_identity(stored) == training_identity(train)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, AttributeError):
        return False


def read_batch(out: str | Path) -> dict:
    """The batch record of a results folder (written by :func:`run_batch`)."""
    out = Path(out)
    path = out / BATCH
    if not path.is_file():
        raise NavtacticError(f"{out} holds no batch run ({BATCH} is missing).")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError):
        data = None
    if (
        not isinstance(data, dict)
        or not isinstance(data.get("cells"), list)
        or not isinstance(data.get("scenarios"), dict)
    ):
        raise NavtacticError(f"{path} is not a batch record of navtactic.")
    return data
