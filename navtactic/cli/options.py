"""What every command group of the CLI shares: the --json flag and its output, option checks and parsers."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from navtactic.errors import NavtacticError

JsonFlag = Annotated[bool, typer.Option("--json", help="End with one JSON line of the results.")]
NetArg = Annotated[str, typer.Argument(help="A .net.xml(.gz) path or a known network name (networks list).")]


def emit(result: dict, as_json: bool, text: str | None = None) -> None:
    """Print a human summary, and with --json the result as the last line."""
    if text:
        typer.echo(text)
    if as_json:
        typer.echo(json.dumps(result, sort_keys=True))


def positive(name: str, value: int | float | None) -> None:
    """Refuse a given ``value`` of option ``name`` that is 0 or less (None: not given)."""
    if value is not None and value <= 0:
        raise NavtacticError(f"{name} must be positive, not {value}.")


def parse_settings(items: list[str]) -> dict:
    """``KEY=VALUE`` pairs into options; VALUE is JSON where it parses (numbers, lists, null), else text."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise NavtacticError(f"--set takes KEY=VALUE, not {item!r}.")
        try:
            out[key.strip().replace("-", "_")] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip().replace("-", "_")] = value
    return out
