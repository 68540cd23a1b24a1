"""NEAT configuration: loading and checking a neat-python file with our sections' classes, and its resolved text.

A config names neat-python's sections plus ours: ``[GridGenome]`` (:mod:`navtactic.learn.neat.genome`),
``[DynamicSpeciesSet]`` (:mod:`navtactic.learn.neat.species`) and ``[ThesisReproduction]``
(:mod:`navtactic.learn.neat.reproduction`), the MultiNEAT pieces that neat-python lacks. The shipped
``thesis.cfg`` documents each MultiNEAT parameter and what it maps to.
"""

from __future__ import annotations

import configparser
import math
import tempfile
from importlib import resources
from pathlib import Path

import neat
import numpy as np

from navtactic.errors import NavtacticError
from navtactic.learn.neat.genome import GridGenome
from navtactic.learn.neat.reproduction import ThesisReproduction
from navtactic.learn.neat.species import DynamicSpeciesSet
from navtactic.learn.runscope import RunRandom

RULES = ("neat-python", "multineat")
"""Whose rule an option of ours follows (weight_mutation, species_offspring, parent_selection): neat-python's, the
default, or MultiNEAT's of mid-2017."""


GENOME_TYPE = GridGenome
"""The genome class configs are made with (a test sets :class:`ObjectGenome`, renamed GridGenome for the
config's section, to compare the two)."""

SECTION_CLASSES = {
    "GridGenome": GridGenome,
    "DynamicSpeciesSet": DynamicSpeciesSet,
    "DefaultStagnation": neat.DefaultStagnation,
    "ThesisReproduction": ThesisReproduction,
}
SECTIONS = ("NEAT", *SECTION_CLASSES)


def shipped_config_path(package: str, name: str) -> Path:
    """A NEAT config file shipped in ``package``'s ``data`` folder (the grid's ``thesis.cfg`` and
    ``fast.cfg``, the highway's ``neat.cfg``)."""
    return Path(str(resources.files(package) / "data" / name))


def read_config_file(path: Path) -> configparser.ConfigParser:
    """Read a config file; a missing file, a file that is not INI, or a missing or unknown section is one
    sentence. Keys are checked by :func:`load_config` against what neat-python reads."""
    if not path.is_file():
        raise NavtacticError(f"NEAT config {path} does not exist.")
    parser = configparser.ConfigParser()
    try:
        parser.read(path, encoding="utf-8")
    except (configparser.Error, UnicodeDecodeError) as exc:
        raise NavtacticError(f"NEAT config {path} is not an INI file ({exc.__class__.__name__}).") from None
    missing = [s for s in SECTIONS if not parser.has_section(s)]
    if missing:
        raise NavtacticError(f"NEAT config {path} has no [{missing[0]}] section.")
    extra = sorted(set(parser.sections()) - set(SECTIONS))
    if extra:
        raise NavtacticError(f"NEAT config {path} has unknown section(s): {', '.join(extra)}.")
    return parser


def load_config(
    path: Path, num_inputs: int, overrides: dict[str, dict[str, str]] | None = None, num_outputs: int = 4
) -> neat.Config:
    """Load and check a neat-python config for a task with ``num_inputs`` inputs and ``num_outputs``
    outputs (the grid: 4, up, down, left, right).

    ``overrides`` maps section -> key -> value (strings
    as in the file, ``--neat-set``), applied before parsing.
    """
    path = Path(path)
    parser = read_config_file(path)
    given = set()
    for section, items in (overrides or {}).items():
        if section not in SECTIONS:
            raise NavtacticError(f"unknown NEAT config section {section!r}; choose one of {', '.join(SECTIONS)}.")
        for key, value in items.items():
            parser[section][key] = str(value)
            given.add((section, key))
    return _parse(parser, str(path), num_inputs, given, num_outputs)


def config_from_text(text: str, num_inputs: int, where: str, num_outputs: int = 4) -> neat.Config:
    """A config from its resolved text (:func:`config_text`), as checkpoints keep it."""
    parser = configparser.ConfigParser()
    try:
        parser.read_string(text)
    except configparser.Error as exc:
        raise NavtacticError(f"{where}: its NEAT config is not an INI text ({exc.__class__.__name__}).") from None
    return _parse(parser, where, num_inputs, set(), num_outputs)


def _parse(
    parser: configparser.ConfigParser, where: str, num_inputs: int, given: set, num_outputs: int = 4
) -> neat.Config:
    """Our checks of the task's needs, then neat-python's own parsing, then unknown keys."""
    g = parser["GridGenome"]
    try:
        inputs, outputs = int(g.get("num_inputs", "")), int(g.get("num_outputs", ""))
    except ValueError:
        raise NavtacticError(f"NEAT config {where}: num_inputs and num_outputs must be integers.") from None
    if inputs != num_inputs or outputs != num_outputs:
        what = "4 outputs (up, down, left, right)" if num_outputs == 4 else f"{num_outputs} outputs"
        raise NavtacticError(
            f"NEAT config {where} has {inputs} inputs and {outputs} outputs, but this task "
            f"needs {num_inputs} inputs and {what}."
        )
    if g.get("feed_forward", "").strip().lower() not in ("true", "1", "yes", "on"):
        raise NavtacticError(
            f"NEAT config {where}: the NEAT learners evolve feed-forward networks only "
            f"(feed_forward = True; the thesis used RecurrentProb = 0)."
        )
    aggregations = g.get("aggregation_options", "").split()
    if aggregations != ["sum"]:
        raise NavtacticError(
            f"NEAT config {where}: the batched evaluator supports the 'sum' aggregation only, "
            f"not {' '.join(aggregations) or 'none'}."
        )
    from navtactic.learn.neat.evaluator import ACTIVATIONS

    bad = [
        a
        for a in g.get("activation_options", "").split() + g.get("output_activation", "").split()
        if a not in ACTIVATIONS
    ]
    if bad:
        raise NavtacticError(
            f"NEAT config {where}: unknown activation(s) {', '.join(bad)}; "
            f"choose from {', '.join(sorted(ACTIVATIONS))}."
        )
    for section, key, default, high, what in (
        ("ThesisReproduction", "mutate_traits_prob", "0", math.inf, "a number of at least 0"),
        ("ThesisReproduction", "tournament_size", "4", math.inf, "a number of at least 0"),
        ("GridGenome", "weight_severe_prob", "0.25", 1.0, "a probability (0 to 1)"),
        ("GridGenome", "weight_average_prob", "0.0", 1.0, "a probability (0 to 1)"),
    ):
        try:
            value = float(parser.get(section, key, fallback=default))
        except ValueError:
            value = math.nan
        if not 0.0 <= value <= high:
            raise NavtacticError(f"NEAT config {where}: {key} must be {what}.")
    for section, key in (
        ("ThesisReproduction", "species_offspring"),
        ("ThesisReproduction", "parent_selection"),
        ("GridGenome", "weight_mutation"),
    ):
        rule = parser.get(section, key, fallback=RULES[0]).strip()
        if rule not in RULES:
            raise NavtacticError(f"NEAT config {where}: {key} must be one of {', '.join(RULES)}, not {rule!r}.")
    with tempfile.TemporaryDirectory() as d:
        file = Path(d) / "config.cfg"
        with file.open("w", encoding="utf-8") as f:
            parser.write(f)
        try:
            config = neat.Config(GENOME_TYPE, ThesisReproduction, DynamicSpeciesSet, neat.DefaultStagnation, str(file))
            _probe(config)
        except Exception as exc:
            if not _raised_by_neat_python(exc):
                raise  # a bug of ours, not a bad value
            text = " ".join(str(exc).split()) or exc.__class__.__name__
            raise NavtacticError(f"NEAT config {where} is not valid for neat-python: {text.rstrip('.')}.") from None
    # neat-python ignores unknown keys in the genome section: a key it does not write back is unknown
    known = configparser.ConfigParser()
    known.read_string(config_text(config))
    for section in SECTIONS:
        unknown = sorted(set(parser[section]) - set(known[section]))
        if unknown:
            first = unknown[0]
            if (section, first) in given:
                raise NavtacticError(f"unknown NEAT parameter {section}.{first}.")
            raise NavtacticError(f"NEAT config {where} has unknown key(s) in [{section}]: {', '.join(unknown)}.")
    return config


def _probe(config: neat.Config) -> None:
    """Make one genome and mutate it: some values (init types, options) are only read then. The probe
    draws from its own random states and leaves the config as it was."""
    gc = config.genome_config
    gc.innovation_tracker = neat.innovation.InnovationTracker()
    try:
        with RunRandom(0).active():
            probe = config.genome_type(0)
            probe.configure_new(gc)
            probe.mutate(gc)
    finally:
        gc.innovation_tracker, gc.node_indexer, gc.rng = None, None, np.random.default_rng(0)


def _raised_by_neat_python(exc: BaseException) -> bool:
    """Whether the innermost frame of navtactic or neat-python that ``exc`` passed through is
    neat-python's: neat-python reports bad values with bare Exception, RuntimeError, AssertionError or
    ValueError, which cannot be told from our own bugs by their type."""
    ours, theirs = Path(__file__).resolve().parents[2], Path(neat.__file__).resolve().parent
    verdict = False
    tb = exc.__traceback__
    while tb is not None:
        file = Path(tb.tb_frame.f_code.co_filename).resolve()
        if file.is_relative_to(theirs):
            verdict = True
        elif file.is_relative_to(ours):
            verdict = False
        tb = tb.tb_next
    return verdict


def config_text(config: neat.Config) -> str:
    """The resolved configuration as neat-python writes it (for the sidecar and checkpoints)."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.cfg"
        config.save(str(p))
        return p.read_text(encoding="utf-8")
