"""A second machine in the same run: numpy with every SIMD dispatch target of this CPU turned off.

numpy picks, per function, the widest SIMD path the CPU has (AVX-512, AVX2, NEON extensions, ...); the
paths round differently in the last bits. `NPY_DISABLE_CPU_FEATURES` set to every dispatch target this
CPU runs leaves numpy on its baseline paths, which every machine of the architecture has: a run with it
and one without bracket what other CPUs of the architecture compute.
"""

import os

try:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
except ImportError:  # numpy < 2
    from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__


def baseline_only():
    """The NPY_DISABLE_CPU_FEATURES value that leaves numpy on its baseline; "" if this CPU has no target."""
    return " ".join(target for target in __cpu_dispatch__ if __cpu_features__.get(target))


def baseline_environment():
    """os.environ for a subprocess whose numpy runs its baseline paths."""
    return dict(os.environ, NPY_DISABLE_CPU_FEATURES=baseline_only())


def widest_target():
    """The last (widest) dispatch target this CPU runs, or "baseline": what names a machine class."""
    running = [target for target in __cpu_dispatch__ if __cpu_features__.get(target)]
    return running[-1] if running else "baseline"
