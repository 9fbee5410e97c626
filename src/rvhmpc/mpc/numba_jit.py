"""The numba decorators of the compiled layer and a monotonic clock callable from compiled code.

Importing this module imports numba (lazily imported by the layer above: ``rvhmpc.mpc`` itself never
needs it). Every kernel is compiled with ``cache=True``: the machine code is stored beside the source in
``__pycache__`` (or under ``$NUMBA_CACHE_DIR``) and loaded by later processes.

**One specialization per kernel.** Every kernel called from compiled code has an explicit signature
(the array types below), so it is compiled (or loaded) exactly once, when its module is imported, and a
call from compiled code with a literal argument (``f(x, 0)``) reuses that specialization instead of
compiling a new one for ``Literal[int](0)`` -- which numba otherwise does, and which, with every caller
linking its callees' code, multiplied the first compilation's time. Only the entry points whose types
depend on the caller (the number of axes) are compiled on first call;
:class:`rvhmpc.mpc.engine.CompiledSearch` makes that call when a controller is constructed, never inside
the control loop.
"""

from __future__ import annotations

import sys

import numpy as np
from llvmlite import ir
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = [
    "B1",
    "BOOL",
    "CLOCK_SUPPORTED",
    "F1",
    "F2",
    "F3",
    "FA2",
    "FLOAT",
    "I1",
    "I2",
    "INT",
    "S1",
    "S2",
    "fview",
    "iview",
    "jit",
    "jit_exact",
    "jit_inline",
    "kernel",
    "kernel_exact",
    "monotonic_ns",
]

#: Argument types of the kernels' explicit signatures: C-contiguous writable arrays (``F1``: float64 1-D,
#: ``F2``/``F3``: 2-/3-D, ``FA2``: float64 2-D of any layout, ``I1``/``I2``: int64, ``S1``/``S2``: int8,
#: ``B1``: bool 1-D) and scalars.
F1, F2, F3 = types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
FA2 = types.float64[:, :]
I1, I2 = types.int64[::1], types.int64[:, ::1]
S1, S2 = types.int8[::1], types.int8[:, ::1]
B1 = types.bool_[::1]
INT, FLOAT, BOOL = types.int64, types.float64, types.boolean

#: LLVM fast-math flags of the QP kernels: reassociation (vectorised dot products) and FMA contraction
#: only; no finite-math assumptions (bounds use +-inf).
FASTMATH = {"reassoc", "contract"}
#: Decorator of the numerical kernels.
jit = njit(cache=True, fastmath=FASTMATH)
#: Decorator of small helpers inlined at numba-IR level into their callers, so that the reference counts
#: of the array views they pass around are pruned (a non-inlined call with ~35 array views costs ~1 us).
jit_inline = njit(cache=True, fastmath=FASTMATH, inline="always")
#: Decorator of code whose floating-point results must match the Python layer bit for bit (the joint
#: cost of eq. 13 and the pick of N*): no reassociation.
jit_exact = njit(cache=True)


def kernel(*argtypes):
    """:data:`jit` with the explicit signature ``argtypes`` (return type inferred): compiled (or loaded
    from the cache) once, at import."""
    return njit(argtypes, cache=True, fastmath=FASTMATH)


def kernel_exact(*argtypes):
    """:data:`jit_exact` with an explicit signature (see :func:`kernel`)."""
    return njit(argtypes, cache=True)


#: CLOCK_MONOTONIC of clock_gettime(2); the same clock as Python's ``time.perf_counter_ns`` on Linux.
_CLOCK_IDS = {"linux": 1, "darwin": 6}
CLOCK_SUPPORTED = sys.platform in _CLOCK_IDS
_CLOCK_ID = _CLOCK_IDS.get(sys.platform, 1)


@intrinsic
def monotonic_ns(typingctx):
    """Nanoseconds of CLOCK_MONOTONIC, from compiled code (a direct call of libc's clock_gettime).

    Only meaningful where :data:`CLOCK_SUPPORTED` is True (Linux, macOS); the controller refuses a deadline
    elsewhere.
    """
    sig = types.int64()

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        ts = builder.alloca(ir.ArrayType(i64, 2))  # struct timespec {int64 tv_sec; int64 tv_nsec}
        fnty = ir.FunctionType(ir.IntType(32), [ir.IntType(32), ts.type])
        fn = builder.module.globals.get("clock_gettime")
        if fn is None:
            fn = ir.Function(builder.module, fnty, name="clock_gettime")
        builder.call(fn, [ir.Constant(ir.IntType(32), _CLOCK_ID), ts])
        zero = ir.Constant(ir.IntType(32), 0)
        sec = builder.load(builder.gep(ts, [zero, ir.Constant(ir.IntType(32), 0)]))
        nsec = builder.load(builder.gep(ts, [zero, ir.Constant(ir.IntType(32), 1)]))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return sig, codegen


@intrinsic
def _voidptr(typingctx, address):
    """The integer ``address`` as a void pointer (for :func:`numba.carray`)."""
    sig = types.voidptr(address)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@jit_inline
def fview(buf, offset, shape):
    """A float64 view of ``buf[offset:]`` with ``shape`` that carries no reference count.

    Views built by slicing share the parent's reference count, and every pass of such a view to a
    function costs two atomic operations on it; in the dual active-set loop, with ~40 views per call,
    that was 75 % of the run time. A :func:`numba.carray` over the raw pointer has no meminfo, so the
    reference-count calls return at once. Valid only while ``buf`` is alive (the caller holds it for
    the whole call; no such view ever leaves compiled code).
    """
    return carray(_voidptr(buf.ctypes.data + 8 * offset), shape, dtype=np.float64)


@jit_inline
def iview(buf, offset, shape):
    """int64 analogue of :func:`fview`."""
    return carray(_voidptr(buf.ctypes.data + 8 * offset), shape, dtype=np.int64)
