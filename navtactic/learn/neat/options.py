"""The options every NEAT learner has (the grid's and the highway's), with their defaults."""

from __future__ import annotations

from typing import Annotated, ClassVar

from navtactic.options import Options, number, path_text, texts, whole


class NeatOptions(Options):
    """The NEAT core's options; a task's learner adds its own fields and may change the defaults."""

    generations: Annotated[int, whole(least=1)] = 100
    minutes: Annotated[int | float | None, number(above=0, optional=True)] = None
    """Wall time of the run [min] (None: ``generations`` alone stops it)."""
    neat_config: Annotated[str | None, path_text()] = None
    """A neat-python config file instead of the learner's shipped one."""
    weights_first: Annotated[int, whole(least=0)] = 0
    checkpoint_every: Annotated[int, whole(least=1)] = 10
    workers: Annotated[int, whole(least=1)] = 2
    neat_set: Annotated[list[str] | None, texts()] = None
    """neat-python settings as ``Section.key=value`` on top of the config file."""

    shipped_config: ClassVar[str] = ""
    """The config file shipped with the learner (``neat_config`` replaces it)."""
