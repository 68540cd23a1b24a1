"""Learner options as models: one typed field per option with its default, checked in one sentence.

Every learner, baseline and router of :mod:`navtactic.registry` declares its options as a subclass of
:class:`Options`. A scenario file's ``options`` (and a command's ``--set`` values) are checked against it
when they are read, before anything trains: an unknown key, or a value of the wrong type or range, is one
:class:`~navtactic.errors.OptionError` naming the learner, the option and what it takes.

The field types keep a value as it was given where the type allows it (a whole number given for a number
stays a whole number, so ``lr = 1`` and ``lr = 1.0`` are the configurations they were before options had
models, and train under the same keys), and turn a whole float into an int where a whole number is
asked for (``updates = 8000.0`` is 8000).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, PlainValidator, ValidationError

from navtactic.errors import OptionError


def _bad(what: str, value: Any) -> ValueError:
    shown = "true or false" if isinstance(value, bool) else repr(value)
    return ValueError(f"takes {what}, not {shown}")


def _range_text(least: float | None, most: float | None, above: float | None, below: float | None) -> str:
    if least is not None and most is not None:
        return f"from {least:g} to {most:g}"
    parts = []
    if least is not None:
        parts.append(f"at least {least:g}")
    if above is not None:
        parts.append(f"above {above:g}")
    if most is not None:
        parts.append(f"at most {most:g}")
    if below is not None:
        parts.append(f"below {below:g}")
    return " and ".join(parts)


def _in_range(value: float, least: float | None, most: float | None, above: float | None, below: float | None) -> None:
    if (
        (least is not None and value < least)
        or (most is not None and value > most)
        or (above is not None and value <= above)
        or (below is not None and value >= below)
    ):
        raise ValueError(f"must be {_range_text(least, most, above, below)}, not {value!r}")


def whole(least: int | None = None, most: int | None = None, optional: bool = False) -> PlainValidator:
    """A whole number (a float with a whole value is taken as that int), within the bounds:
    ``Annotated[int, whole(least=1)]``."""

    def check(value: Any) -> int | None:
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _bad("a whole number", value)
        if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
            raise _bad("a whole number", value)
        _in_range(value, least, most, None, None)
        return int(value)

    return PlainValidator(check)


def number(
    least: float | None = None,
    most: float | None = None,
    above: float | None = None,
    below: float | None = None,
    optional: bool = False,
) -> Any:
    """A finite number within the bounds, kept as given (an int stays an int)."""

    def check(value: Any) -> int | float | None:
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise _bad("a number", value)
        _in_range(value, least, most, above, below)
        return value

    return PlainValidator(check)


def word(*choices: str, optional: bool = False) -> PlainValidator:
    """One of ``choices`` (any text when none are given): ``Annotated[str, word("a", "b")]``."""

    def check(value: Any) -> str | None:
        if value is None and optional:
            return None
        if not isinstance(value, str):
            raise _bad("a word" if not choices else f"one of {', '.join(choices)}", value)
        if choices and value not in choices:
            raise ValueError(f"takes one of {', '.join(choices)}, not {value!r}")
        return value

    check.choices = choices  # type: ignore[attr-defined]  # read by choices()
    return PlainValidator(check)


def choices(model: type[Options], key: str) -> tuple[str, ...]:
    """The values the word option ``key`` of ``model`` takes (empty: any word, or not a word option)."""
    for m in model.model_fields[key].metadata:
        if isinstance(m, PlainValidator) and hasattr(m.func, "choices"):
            return tuple(m.func.choices)
    return ()


def flag() -> PlainValidator:
    """true or false: ``Annotated[bool, flag()]``."""

    def check(value: Any) -> bool:
        if not isinstance(value, bool):
            raise _bad("true or false", value)
        return value

    return PlainValidator(check)


def sizes() -> PlainValidator:
    """A non-empty list of positive whole numbers (layer sizes): ``Annotated[list[int], sizes()]``."""

    def check(value: Any) -> list[int]:
        if (
            not isinstance(value, list)
            or not value
            or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)
        ):
            raise _bad("a list of positive whole numbers", value)
        return list(value)

    return PlainValidator(check)


def texts(optional: bool = True) -> PlainValidator:
    """A list of texts (``Section.key=value`` settings), or None: ``Annotated[list[str] | None, texts()]``."""

    def check(value: Any) -> list[str] | None:
        if value is None and optional:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise _bad("a list of texts", value)
        return list(value)

    return PlainValidator(check)


def path_text() -> PlainValidator:
    """A file path, kept as text (so checkpoints and sidecars stay JSON), or None:
    ``Annotated[str | None, path_text()]``."""

    def check(value: Any) -> str | None:
        if value is None:
            return None
        if not isinstance(value, str) and not hasattr(value, "__fspath__"):
            raise _bad("a file path", value)
        return str(value)

    return PlainValidator(check)


class Options(BaseModel):
    """A learner's options: each field one option with its default. Subclasses add fields."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    about: ClassVar[dict[str, str]] = {}
    """One line per option for help texts (optional)."""
    later: ClassVar[tuple[str, ...]] = ()
    """Options added after policies had been trained without them: :meth:`keyed` leaves them out at their
    default, so that those policies keep their training keys."""

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        """Every option with its default value."""
        return cls().model_dump()

    @classmethod
    def names(cls) -> list[str]:
        return list(cls.model_fields)

    @classmethod
    def check(cls, values: dict[str, Any], who: str) -> Options:
        """``values`` as this model (defaults under them); an unknown option or a bad value is one
        :class:`OptionError` naming ``who`` (the learner) and the option."""
        unknown = sorted(set(values) - set(cls.model_fields))
        if unknown:
            takes = ", ".join(cls.model_fields) or "none"
            raise OptionError(f"{who} does not take the option(s) {', '.join(unknown)}; its options: {takes}.")
        try:
            return cls.model_validate(values)
        except ValidationError as exc:
            err = exc.errors(include_url=False)[0]
            key = ".".join(map(str, err["loc"]))
            msg = err["msg"].removeprefix("Value error, ")
            raise OptionError(f"{who} option {key} {msg}.") from None

    @classmethod
    def keyed(cls, values: dict[str, Any]) -> dict[str, Any]:
        """Resolved options as a training key holds them: the :attr:`later` ones left out at their default."""
        return {k: v for k, v in values.items() if not (k in cls.later and v == cls.model_fields[k].default)}

    @classmethod
    def resolve(cls, values: dict[str, Any], who: str) -> dict[str, Any]:
        """Every option as a plain dict: :meth:`defaults`, with the given ones (checked) on top."""
        return {**cls.defaults(), **cls.check(values, who).model_dump(exclude_unset=True)}


class NoOptions(Options):
    """A baseline or router that takes no options."""
