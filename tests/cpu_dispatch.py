"""A second machine in the same run: numpy with every SIMD dispatch target of this CPU turned off.

numpy picks, per function, the widest SIMD path the CPU has (AVX-512, AVX2, NEON extensions, ...); the
paths round differently in the last bits. `NPY_DISABLE_CPU_FEATURES` set to every dispatch target this
CPU runs leaves numpy on its baseline paths, which every machine of the architecture has: a run with it
and one without bracket what other CPUs of the architecture compute. numpy's OpenBLAS chooses its kernels
by the CPU on its own, and its AVX-512 kernels sum matrix products in another order than its AVX2 ones:
`OPENBLAS_CORETYPE` set to the architecture's baseline kernel (no fused multiply-adds) does that part
(it gives here what an AVX-512 CPU gave: hermite5's qdd_d 5.1e-9 relative off the C code's).
"""

import ctypes
import os
import platform
from pathlib import Path

import numpy as np

try:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
except ImportError:  # numpy < 2
    from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__


def _running():
    """The dispatch targets this CPU runs, narrowest first."""
    return [target for target in __cpu_dispatch__ if __cpu_features__.get(target)]


def baseline_only():
    """The NPY_DISABLE_CPU_FEATURES value that leaves numpy on its baseline; "" if this CPU has no target."""
    return " ".join(_running())


BASELINE_BLAS = {"x86_64": "Prescott", "AMD64": "Prescott", "aarch64": "ARMV8", "arm64": "ARMV8"}


def baseline_environment():
    """os.environ for a subprocess whose numpy runs its baseline paths, its OpenBLAS included."""
    environment = dict(os.environ, NPY_DISABLE_CPU_FEATURES=baseline_only())
    # A kernel the machine's own environment chose stays: it is set where an OpenBLAS build computes wrong
    # results or crashes with the kernel it would pick itself.
    if platform.machine() in BASELINE_BLAS and "OPENBLAS_CORETYPE" not in os.environ:
        environment["OPENBLAS_CORETYPE"] = BASELINE_BLAS[platform.machine()]
    return environment


def widest_target():
    """The last (widest) dispatch target this CPU runs, or "baseline": what names a machine class."""
    running = _running()
    return running[-1] if running else "baseline"


def blas_kernel():
    """The kernel set numpy's OpenBLAS runs here ("Haswell", "SkylakeX", ...), or "" where it cannot tell."""
    for library in (Path(np.__file__).parent.parent / "numpy.libs").glob("*openblas*"):
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename", "openblas_get_corename"):
            function = getattr(ctypes.CDLL(str(library)), name, None)
            if function is not None:
                function.restype = ctypes.c_char_p
                return function().decode()
    return ""
