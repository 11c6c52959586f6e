"""Uniform draws from the run's numpy generator inside compiled kernels (numba).

A learner's kernels draw their Boltzmann uniforms themselves instead of receiving an array that
``rng.random(out=u)`` filled (a numpy call that cost about as much as the kernel call). They call the bit
generator's own C ``next_double`` through numpy's documented ctypes interface (``BitGenerator.ctypes``), the
function ``Generator.random`` calls for each float64, so the draws and the generator's state afterwards are
the same (`tests/sqkf/test_sqkf_kernels.py` checks four bit generators).
"""

from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


def generator_draw(rng: np.random.Generator) -> tuple[int, int]:
    """(next_double, state address) of `rng`'s bit generator, numpy's ctypes interface (``BitGenerator.ctypes``)
    for compiled code: `draw_uniform` with them returns what ``rng.random()`` would, and advances `rng` alike.

    The addresses stay valid while `rng` lives; the kernel does not take the generator's lock, so the learner
    must not share `rng` with another thread while it acts (it never did: a learner is not thread-safe).
    """
    handle = rng.bit_generator.ctypes
    return ctypes.cast(handle.next_double, ctypes.c_void_p).value, int(handle.state_address)


@intrinsic
def draw_uniform(typingctx, fn, state):  # type: ignore[no-untyped-def]
    """One uniform in [0, 1) from the bit generator behind `generator_draw`'s (fn, state): a call of its C
    ``next_double(state)``, the function that ``Generator.random`` calls for each float64 it returns."""
    sig = types.float64(types.intp, types.intp)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        void_p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.DoubleType(), [void_p])
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [builder.inttoptr(args[1], void_p)])

    return sig, codegen


class GeneratorDraws:
    """The (next_double, state) addresses of a learner's generator (`generator_draw`), taken anew when the
    learner's ``rng`` is another object, and dropped when the learner is copied or pickled (they are
    addresses inside this process's generator): mix into a learner that has ``rng``."""

    rng: np.random.Generator
    _draw_rng: np.random.Generator | None = None
    _draw: tuple[int, int] = (0, 0)

    def _draws(self) -> tuple[int, int]:
        rng = self.rng
        if rng is not self._draw_rng:
            self._draw = generator_draw(rng)
            self._draw_rng = rng
        return self._draw

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state.pop("_draw_rng", None)
        state.pop("_draw", None)
        return state
