"""The one place that holds the numba compilation flags.

Measured on the target machines (see ``shared/NUMBA_NOTES.md``): the pair loop only vectorises with
``fastmath`` and ``error_model="numpy"``, and a max-reduction written with LLVM's ``maxnum``
intrinsic (numba's ``max`` is a compare+select the vectoriser refuses). Every compiled function is
cached on disk so that a second run starts in seconds.
"""

from __future__ import annotations

import os

# Threads sleep instead of spinning while they wait for the next parallel region. With OpenMP's
# default (spin, then sleep) a 2-thread run on a machine that other jobs keep busy was slower than
# 1 thread (median 0.86x over 6 processes), against 1.31x with passive waiting, measured with
# benchmarks/bench_dambreak.py beside four 1-thread runs on 2 cores (docs/performance.md). Set before numba loads its OpenMP
# threading layer (at the first parallel call); a user's own setting wins. The layer is numba's
# default choice (TBB if installed, else OpenMP, else its workqueue).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic, overload

#: Flags for serial kernels (sorting, integration, reductions).
SERIAL = dict(cache=True, nogil=True, fastmath=True, error_model="numpy")
#: Flags for the parallel pair loop (``prange`` over particles, no atomics).
PARALLEL = dict(cache=True, nogil=True, fastmath=True, error_model="numpy", parallel=True)
#: Flags for checks that must see NaN/Inf (fastmath would let LLVM assume they never occur).
GUARD = dict(cache=True, nogil=True, error_model="numpy")
#: The same, for the per-step pass over all fluid particles.
GUARD_PARALLEL = dict(cache=True, nogil=True, error_model="numpy", parallel=True)
#: Inlined helpers of the guards (no fastmath, like them).
INLINE_GUARD = dict(cache=True, error_model="numpy", inline="always")
#: Flags for small inlined helpers (kernels, equation-of-state terms, pair terms).
INLINE = dict(cache=True, fastmath=True, error_model="numpy", inline="always")

#: Particles per work item of the parallel passes over particles (the pair loop, the mDBC wall
#: pass): consecutive particles for cache locality, the chunks dealt round-robin to the threads.
CHUNK = 64


def _float_intrinsic(llvm_name: str, doc: str):
    """A two-argument float intrinsic (``llvm.<name>.f32/.f64``) callable from jitted code."""

    def typer(typingctx, a, b):
        if not (isinstance(a, types.Float) and a == b):
            return None
        sig = a(a, b)

        def codegen(context, builder, signature, args):
            lty = context.get_value_type(signature.return_type)
            fnty = ir.FunctionType(lty, [lty, lty])
            suffix = "f64" if lty == ir.DoubleType() else "f32"
            fn = cgutils.get_or_insert_function(builder.module, fnty, f"{llvm_name}.{suffix}")
            return builder.call(fn, args)

        return sig, codegen

    typer.__name__ = llvm_name.rsplit(".", 1)[-1]
    typer.__doc__ = doc
    return intrinsic(typer)


fmax = _float_intrinsic("llvm.maxnum", "``max(a, b)`` lowered to ``llvm.maxnum`` so reductions over "
                        "it vectorise (numba's ``max`` is a compare+select the vectoriser refuses).")
fmin = _float_intrinsic("llvm.minnum", "``min(a, b)`` lowered to ``llvm.minnum`` (vectorisable).")


def real(like, value):
    """``value`` in the floating-point type of ``like``.

    In compiled code a float literal is float64 and would promote float32 arithmetic to float64;
    writing constants as ``real(x, 0.5)`` keeps a float32 pair loop in float32 (the cast of a
    literal is folded at compile time). From Python it is a plain float, or a numpy scalar of
    ``like``'s type when ``like`` is one (numba's CUDA simulator runs kernels as Python: a float32
    kernel then keeps float32 sums there too).
    """
    if isinstance(like, np.floating):
        return like.dtype.type(value)
    return float(value)


@overload(real, inline="always")
def _real_overload(like, value):
    if like == types.float32:
        return lambda like, value: np.float32(value)
    if isinstance(like, types.Float):
        return lambda like, value: np.float64(value)
    return None


class Specialised:
    """A numba function specialised on leading compile-time constants (its ``literally`` arguments).

    Calling a function that uses ``numba.literally`` through its dispatcher re-runs type inference
    on every call (~30 ms for the pair loop) before it finds the literal specialisation. This
    compiles the specialisation once (from the on-disk cache when present) for the types of the
    first call's arguments and then calls it directly.
    """

    def __init__(self, dispatcher, *constants):
        self.dispatcher = dispatcher
        self.constants = constants
        self._entry = None
        self._types = None

    def __call__(self, *args):
        if self._entry is None:
            self._types = tuple(numba.typeof(a) for a in args)
            sig = tuple(types.literal(c) for c in self.constants) + self._types
            self.dispatcher.compile(sig)
            self._entry = self.dispatcher.get_overload(sig)
        return self._entry(*self.constants, *args)


def threads_error(n: int | None) -> str | None:
    """Why ``n`` numba threads cannot be used (None: they can, or ``n`` is None)."""
    if n is not None and not 1 <= n <= numba.config.NUMBA_NUM_THREADS:
        return f"--threads {n}: expected 1..{numba.config.NUMBA_NUM_THREADS} (cores available to numba)"
    return None


def set_threads(n: int | None) -> int:
    """Set the number of numba threads (``None`` keeps the default); returns the number in use."""
    if n is not None:
        problem = threads_error(n)
        if problem:
            raise ValueError(problem)
        numba.set_num_threads(n)
    return numba.get_num_threads()


def threading_layer() -> str:
    """The numba threading layer in use (known only after a parallel function has run)."""
    try:
        return numba.threading_layer()
    except ValueError:
        return os.environ.get("NUMBA_THREADING_LAYER", "default")
