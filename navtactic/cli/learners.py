"""The learners command: every level, its learners, baselines and routers, and each one's options with defaults."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from navtactic.cli.options import JsonFlag, emit


def learners(
    level: Annotated[
        str | None, typer.Argument(help="One level (grid, highway, corridor, navigation); default all.")
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """What a scenario file's policies and --algo may name: each level's learners with their budget and options."""
    from navtactic import registry
    from navtactic.options import choices

    names = [level] if level is not None else list(registry.levels())
    rows, text = [], []
    for name in names:
        lv = registry.level(name)
        text.append(f"{lv.name} ({lv.about})" if lv.about else lv.name)
        for e in lv.entries():
            defaults = e.options.defaults()
            rows.append(
                {
                    "level": lv.name,
                    "name": e.name,
                    "role": e.role,
                    "about": e.about,
                    "budget": e.budget,
                    "options": defaults,
                    "choices": {k: list(c) for k in defaults if (c := choices(e.options, k))},
                }
            )
            budget = f", budget in {e.budget}" if e.budget else ""
            text.append(f"  {e.name:<12} {e.role}{budget}: {e.about}")
            for key, value in defaults.items():
                allowed = choices(e.options, key)
                shown = json.dumps(value) + (f" (one of {', '.join(allowed)})" if allowed else "")
                text.append(f"      {key} = {shown}")
    emit({"learners": rows}, as_json, "\n".join(text))
