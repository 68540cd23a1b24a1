"""The one rule for seeds: a whole number from 0 to MAX_SEED, checked where a seed comes in (CLI and library).

Why this bound: every seed of a run ends in some generator, and the narrowest of them sets the rule. SUMO's
``--seed`` is a C ``int`` (it refuses 2**31 and up), numpy's legacy seeding (``np.random.seed``, which SB3's
``set_random_seed`` and numba's ``np.random.seed`` call) takes up to 2**32 - 1, and torch, ``random`` and
``numpy.random.default_rng`` take more. So one number serves every command and file alike: 2**31 - 1.
Negative seeds are refused too: numpy's generators refuse them, and the evaluation seeds of a block
(``EVAL_SEED_BASE + seed * episodes + i``) stay above the training seeds only for a seed of 0 or more.
"""

from __future__ import annotations

import operator
from typing import SupportsIndex, cast

from navtactic.errors import NavtacticError

MAX_SEED = 2**31 - 1
"""The largest seed navtactic takes (SUMO's ``--seed`` is a C ``int``)."""


def check_seed(value: object, what: str = "seed") -> int:
    """``value`` as an ``int`` if it is a whole number from 0 to :data:`MAX_SEED`; else a NavtacticError naming
    ``what`` (an option such as ``--seed``, or a parameter such as ``split_seed``)."""
    try:  # operator.index raises TypeError for anything that is no index
        seed = None if isinstance(value, bool) else operator.index(cast(SupportsIndex, value))
    except TypeError:
        seed = None
    if seed is None or not 0 <= seed <= MAX_SEED:
        shown = repr(value) if seed is None else seed
        raise NavtacticError(f"{what} must be a whole number from 0 to {MAX_SEED:,}, not {shown}.")
    return seed
