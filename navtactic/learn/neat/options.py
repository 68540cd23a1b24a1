"""The options every NEAT learner has (the grid's and the highway's), with their defaults."""

from __future__ import annotations

from typing import ClassVar

from navtactic.options import Options, number, path_text, texts, whole


class NeatOptions(Options):
    """The NEAT core's options; a task's learner adds its own fields and may change the defaults."""

    generations: whole(least=1) = 100
    minutes: number(above=0, optional=True) = None
    """Wall time of the run [min] (None: ``generations`` alone stops it)."""
    neat_config: path_text() = None
    """A neat-python config file instead of the learner's shipped one."""
    weights_first: whole(least=0) = 0
    checkpoint_every: whole(least=1) = 10
    workers: whole(least=1) = 2
    neat_set: texts() = None
    """neat-python settings as ``Section.key=value`` on top of the config file."""

    shipped_config: ClassVar[str] = ""
    """The config file shipped with the learner (``neat_config`` replaces it)."""
