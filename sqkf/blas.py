"""scipy's BLAS with leading dimensions, and OpenBLAS's per-thread thread count (for the Kalman filter).

The filter works on the leading block of arrays larger than the block, which needs the BLAS routines'
leading-dimension arguments; scipy's Python wrappers do not take them, its `cython_blas` table does.
"""

from __future__ import annotations

import ctypes
from typing import Any

import scipy.linalg.cython_blas as _cython_blas

#: OpenBLAS runs a gemv on one thread below 2304·4 matrix entries (interface/gemv.c); below this size the
#: filter's per-step gemv needs no thread limit (and in numpy has less call overhead than ctypes plus the
#: thread switch).
GEMV_ONE_THREAD_BELOW = 9216


def blas_function(name: str, n_args: int) -> Any:
    """A BLAS routine from scipy's `cython_blas` table, callable through ctypes (it takes leading dimensions,
    which scipy's Python wrappers do not, so a routine can work on the leading block of a larger array)."""
    capsule = _cython_blas.__pyx_capi__[name]
    api = ctypes.pythonapi
    api.PyCapsule_GetName.restype = ctypes.c_char_p
    api.PyCapsule_GetName.argtypes = [ctypes.py_object]
    api.PyCapsule_GetPointer.restype = ctypes.c_void_p
    api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
    ptr = api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule))
    return ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * n_args))(ptr)


class DlInfo(ctypes.Structure):
    _fields_ = [("dli_fname", ctypes.c_char_p), ("dli_fbase", ctypes.c_void_p),
                ("dli_sname", ctypes.c_char_p), ("dli_saddr", ctypes.c_void_p)]


def thread_limiter(fn: Any) -> Any:
    """``openblas_set_num_threads_local`` of the BLAS library behind `fn` (found through the module that holds
    it and that module's dependencies), or None where there is no such function.

    The filter's BLAS calls run with one thread, set for the calling thread only and restored after each
    call. OpenBLAS threads a gemv from ~9,000 matrix entries and a syrk from small sizes on; with 2 shared
    cores, waking its threads cost far more than the work (measured in `sqkf train`, state key mode: the
    filter step took 2–5× longer with the default thread count), and sweeps already run one process per core.
    """
    try:
        libdl = ctypes.CDLL(None)
        info = DlInfo()
        if not libdl.dladdr(ctypes.cast(fn, ctypes.c_void_p), ctypes.byref(info)) or not info.dli_fname:
            return None
        setter = ctypes.CDLL(info.dli_fname.decode()).openblas_set_num_threads_local
    except (OSError, AttributeError):
        return None
    setter.restype = ctypes.c_int
    setter.argtypes = [ctypes.c_int]
    return setter
