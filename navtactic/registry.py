"""One list of every level and its learners, baselines and routers: what the CLI, the scenario schema, the batch
runner and the policy loader know of them.

A :class:`~navtactic.level.Learner` declares its level (``grid``, ``highway``, ``navigation``), its name, its
role (a learner trains; a baseline or a router does not), what its budget counts, its options model (with the
defaults, :mod:`navtactic.options`), how it trains and how a saved policy of it loads. The levels' own modules
declare their learners (``navtactic.grid.level``, ``navtactic.highway.level``, ``navtactic.nav.level``; the
``sumo`` level of ``navtactic.sumo.level`` drives the highway's);
:func:`register` and :func:`register_level` add more (a research extension's learner or level) without editing
navtactic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navtactic.artifacts import read_sidecar
from navtactic.errors import NavtacticError, PolicyFileError
from navtactic.grid import level as _grid
from navtactic.highway import level as _highway
from navtactic.level import Learner, Level, Role, policy_level
from navtactic.nav import level as _nav
from navtactic.sumo import level as _sumo

_LEVELS: dict[str, Level] = {lv.name: lv for module in (_grid, _highway, _nav, _sumo) for lv in module.LEVELS}


def levels() -> dict[str, Level]:
    """Every level by the name scenario files give it, in the order they were declared."""
    return dict(_LEVELS)


def level(name: str) -> Level:
    """The level ``name``; an unknown one is one sentence naming the levels there are."""
    found = _LEVELS.get(name)
    if found is None:
        raise NavtacticError(f"unknown level {name!r}; choose one of {', '.join(_LEVELS)}.")
    return found


def register_level(new: Level) -> Level:
    """Add a level (an object of a :class:`~navtactic.level.Level` subclass); a name already taken is refused."""
    if _LEVELS.get(new.name, new) is not new:
        raise NavtacticError(f"there is already a level {new.name!r}.")
    _LEVELS[new.name] = new
    return new


def register(entry: Learner) -> Learner:
    """Add a learner (or baseline or router) to its level (and every level that shares that level's table)."""
    return level(entry.level).add(entry)


def learners(level_name: str, *roles: Role) -> list[Learner]:
    """The learners of ``level_name`` of ``roles`` (all, when none are named), in the order they were declared."""
    return level(level_name).entries(*roles)


def names(level_name: str, *roles: Role) -> list[str]:
    return [e.name for e in learners(level_name, *roles)]


def learner(level_name: str, name: str) -> Learner:
    """The learner ``name`` of ``level_name``; an unknown one is one sentence naming those there are."""
    return level(level_name).learner(name)


def load_policy(directory: str | Path, level_name: str | None = None) -> tuple[Any, dict]:
    """The policy saved in ``directory`` and its sidecar (refused unless it is of ``level_name``, when given),
    loaded by its level (:meth:`~navtactic.level.Level.load`)."""
    if level_name is not None:
        return level(level_name).load(directory)
    sidecar = read_sidecar(directory)
    found = policy_level(sidecar)
    saving = {lv.policy_level: lv for lv in _LEVELS.values() if any(e.saves_policy for e in lv.entries())}
    if found not in saving:
        raise PolicyFileError(
            f"{directory} holds no policy of a known level: its sidecar names neither a grid spec "
            f"nor a level ({', '.join(saving)})."
        )
    return saving[found].load(directory)
