"""highway-env's scalar arithmetic in the kernels: numpy's own tan, arctan, arcsin and power loops, read out
of numpy's ufuncs through ctypes, and the small helpers of ``highway_env.utils`` (``not_zero``,
``wrap_to_pi``) and ``np.clip`` on one number."""

from __future__ import annotations

from typing import cast

import numpy as np

from navtactic.highway.sim.layout import PI, inline

# --- numpy's own tan, arctan, arcsin and power ------------------------------------------------------------
#
# numpy computes these four with its own (SIMD) loops, which may round the last bit differently from the
# C library that numba's np.tan & co. call. Mostly that is noise well under 1e-6 m; but a corridor car
# standing at a lane's end with a slightly negative speed steers through an unstable loop that doubles
# such a difference every step or so. So the corridor calls numpy's own loops (the ufunc's 'd' loop,
# registered as a symbol that the compiled code links to, so cached kernels find it in every process).


def _ufunc_loop(ufunc: np.ufunc, codes: str) -> int:
    """The address of ``ufunc``'s inner loop for the type codes (PyUFuncObject's public layout)."""
    import ctypes

    base = id(ufunc)
    # the pointers a ufunc holds are never NULL (c_void_p reads NULL as None)
    functions = cast(int, ctypes.c_void_p.from_address(base + 32).value)
    ntypes = ctypes.c_int.from_address(base + 48).value
    types = ctypes.string_at(cast(int, ctypes.c_void_p.from_address(base + 64).value), ntypes * ufunc.nargs)
    want = bytes(np.dtype(c).num for c in codes)
    index = [types[i * ufunc.nargs : (i + 1) * ufunc.nargs] for i in range(ntypes)].index(want)
    return int(cast(int, ctypes.c_void_p.from_address(functions + 8 * index).value))


def _numpy_intrinsic(symbol: str, nin: int):
    """A numba intrinsic calling the numpy loop registered as ``symbol`` on ``nin`` float64 numbers."""
    from llvmlite import ir
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    def codegen(context, builder, signature, args):
        i8p, intp, double = ir.IntType(8).as_pointer(), ir.IntType(64), ir.DoubleType()
        loop = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.VoidType(), [i8p.as_pointer(), intp.as_pointer(), intp.as_pointer(), i8p]),
            symbol,
        )
        values = cgutils.alloca_once(builder, double, size=nin + 1)
        pointers = cgutils.alloca_once(builder, i8p, size=nin + 1)
        steps = cgutils.alloca_once(builder, intp, size=nin + 1)
        dims = cgutils.alloca_once(builder, intp)
        for j in range(nin + 1):
            if j < nin:
                builder.store(args[j], builder.gep(values, [ir.Constant(intp, j)]))
            builder.store(
                builder.bitcast(builder.gep(values, [ir.Constant(intp, j)]), i8p),
                builder.gep(pointers, [ir.Constant(intp, j)]),
            )
            builder.store(ir.Constant(intp, 8), builder.gep(steps, [ir.Constant(intp, j)]))
        builder.store(ir.Constant(intp, 1), dims)
        builder.call(loop, [pointers, dims, steps, ir.Constant(i8p, None)])
        return builder.load(builder.gep(values, [ir.Constant(intp, nin)]))

    if nin == 1:

        def call(typingctx, x):
            return types.float64(types.float64), codegen
    else:
        # numba reads the intrinsic's arity from its signature: one name, two signatures
        def call(typingctx, x, y):  # type: ignore[misc]
            return types.float64(types.float64, types.float64), codegen

    call.__name__ = symbol
    return intrinsic(call)


def _register_numpy_loops() -> bool:
    """Register numpy's loops for the intrinsics; False (and the corridor is refused) if numpy's layout
    is not the expected one or the loops do not give numpy's own results."""
    import ctypes

    from llvmlite import binding

    loop_type = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
    sample = np.random.default_rng(0).uniform(0.01, 0.99, (2, 64))
    try:
        for name, ufunc, codes in (
            ("tan", np.tan, "dd"),
            ("arctan", np.arctan, "dd"),
            ("arcsin", np.arcsin, "dd"),
            ("power", np.power, "ddd"),
        ):
            address = _ufunc_loop(ufunc, codes)
            arrays = [np.ascontiguousarray(sample[j]) for j in range(ufunc.nin)] + [np.empty(64)]
            pointers = (ctypes.c_void_p * len(arrays))(*[a.ctypes.data for a in arrays])
            dims, steps = (ctypes.c_ssize_t * 1)(64), (ctypes.c_ssize_t * len(arrays))(*[8] * len(arrays))
            loop_type(address)(ctypes.addressof(pointers), ctypes.addressof(dims), ctypes.addressof(steps), None)
            if not np.array_equal(arrays[-1], ufunc(*arrays[:-1])):
                return False
            binding.add_symbol(f"navtactic_numpy_{name}", address)
    except (ValueError, OSError, TypeError):
        return False
    return True


NUMPY_LOOPS = _register_numpy_loops()
"""Whether numpy's own tan, arctan, arcsin and power loops are there for the corridor's kernels."""
np_tan = _numpy_intrinsic("navtactic_numpy_tan", 1)
np_arctan = _numpy_intrinsic("navtactic_numpy_arctan", 1)
np_arcsin = _numpy_intrinsic("navtactic_numpy_arcsin", 1)
np_power = _numpy_intrinsic("navtactic_numpy_power", 2)


@inline
def tan(x: float, exact: bool) -> float:
    return np_tan(x) if exact else np.tan(x)


@inline
def arctan(x: float, exact: bool) -> float:
    return np_arctan(x) if exact else np.arctan(x)


@inline
def arcsin(x: float, exact: bool) -> float:
    return np_arcsin(x) if exact else np.arcsin(x)


@inline
def power(x: float, y: float, exact: bool) -> float:
    return np_power(x, y) if exact else np.power(x, y)


@inline
def not_zero(x: float) -> float:
    if abs(x) > 1e-2:
        return x
    if x >= 0:
        return 1e-2
    return -1e-2


@inline
def wrap_to_pi(x: float) -> float:
    return ((x + PI) % (2 * PI)) - PI


@inline
def clamp(x: float, low: float, high: float) -> float:
    return min(max(x, low), high)
