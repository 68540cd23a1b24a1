"""numpy's vectorised kernels pinned to the AVX2 level, so that a run on an AVX-512 CPU takes the code paths it
takes on an AVX2 one (the golden records under ``tests/data`` were written on AVX2 machines).

numpy picks its SIMD kernels (``np.sin``, ``np.cos``, ``np.hypot`` and the like) by the CPU's instruction set when
it is imported; its AVX-512 kernels round some last bits differently, and highway-env's arithmetic, through them,
parts from a record of an AVX2 machine after a few steps. ``NPY_DISABLE_CPU_FEATURES`` turns those kernels off
(on a CPU without them it changes nothing); it takes effect only if set before numpy is first imported, so this
module imports nothing.
"""

from __future__ import annotations

import os
import sys

AVX512 = "X86_V4 AVX512_ICL AVX512_SPR"
"""numpy's (2.x) names of its AVX-512 feature groups; a name the CPU lacks is ignored."""


def pin_numpy_kernels() -> bool:
    """Set ``NPY_DISABLE_CPU_FEATURES`` to :data:`AVX512` unless it is set already; False where numpy is imported
    already (then it is too late for this process, though not for the processes it starts)."""
    os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", AVX512)
    return "numpy" not in sys.modules
