"""Saving and loading artifacts: atomic writes, JSON sidecars with config, seed, versions and metrics."""

from __future__ import annotations

import json
import os
import platform
import tempfile
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

from navtactic.errors import NavtacticError, PolicyFileError

SIDECAR = "policy.json"
_VERSIONED = (
    "navtactic",
    "numpy",
    "torch",
    "gymnasium",
    "neat-python",
    "stable-baselines3",
    "highway-env",
    "sumolib",
    "libsumo",
)


def package_versions() -> dict[str, str]:
    """Versions of the packages that shape results, plus the Python version."""
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()
"""The process's umask, read once at import: reading it means setting it, which would race with files
that other threads (torch's, Ray's) create meanwhile."""


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file in the folder of ``path``, then rename it over ``path``.

    A crash or an exception inside ``write`` leaves any earlier file at ``path`` untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_UMASK)  # mkstemp's 0600 would make every result private
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write text atomically."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def atomic_write_json(path: str | Path, data: Any) -> Path:
    """Write JSON atomically, indented and with sorted keys so that files diff well."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def run_environment() -> dict:
    """The benchmarks' ``environment`` block: CPUs, Python version, and the load average as a run ends (what ran a
    batch is navtactic.batch.store.machine)."""
    import os
    import platform

    return {
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "loadavg_1min_end": round(os.getloadavg()[0], 2),
    }


def measured_report(
    results: str | Path,
    stem: str,
    measure: Callable[[], dict],
    report: Callable[[dict], str],
    report_only: bool = False,
) -> Path:
    """A benchmark's write-up: ``measure()`` into ``results/stem.json`` (or, with ``report_only``, that
    JSON as it is), then ``report`` of it into ``results/stem.md``; the path of the .md."""
    results = Path(results)
    path = results / f"{stem}.json"
    data = json.loads(path.read_text(encoding="utf-8")) if report_only else measure()
    if not report_only:
        atomic_write_json(path, data)
    return atomic_write_text(results / f"{stem}.md", report(data))


def read_text(path: str | Path, what: str) -> str:
    """A text file's content; a file that cannot be read (missing, a folder, not UTF-8) is a NavtacticError
    naming ``what``."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        raise NavtacticError(f"{what} {path} cannot be read.") from None


def read_json(path: str | Path, what: str) -> Any:
    """Read a JSON file; a missing or corrupt file is a NavtacticError naming ``what``."""
    path = Path(path)
    if not path.is_file():
        raise NavtacticError(f"{what} {path} does not exist.")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise NavtacticError(f"{what} {path} is not valid JSON ({exc.__class__.__name__}).") from None


def write_sidecar(
    directory: str | Path, *, kind: str, config: dict, seed: int, metrics: dict, extra: dict | None = None
) -> Path:
    """Write the JSON sidecar that describes a saved policy: what it is, how it was made, how it did."""
    data = {"kind": kind, "config": config, "seed": seed, "versions": package_versions(), "metrics": metrics}
    if extra:
        data.update(extra)
    return atomic_write_json(Path(directory) / SIDECAR, data)


def read_sidecar(directory: str | Path) -> dict:
    """Read the sidecar of a policy folder; a missing folder or sidecar is a clear error."""
    directory = Path(directory)
    if not directory.is_dir():
        raise PolicyFileError(f"model directory {directory} does not exist.")
    try:
        data = read_json(directory / SIDECAR, "model sidecar")
    except NavtacticError as exc:
        raise PolicyFileError(str(exc)) from None
    if not isinstance(data, dict) or "kind" not in data:
        raise PolicyFileError(f"{directory / SIDECAR} is not a navtactic policy sidecar (no 'kind').")
    return data
