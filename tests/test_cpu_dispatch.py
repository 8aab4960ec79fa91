"""tests/cpu_dispatch.py's second machine is one: it rounds what an AVX-512 CPU rounds otherwise."""

import os
import platform
import subprocess
import sys

import pytest
from cpu_dispatch import __cpu_features__, baseline_environment

# The quintic Hermite resampling's basis weights are matrix products (OpenBLAS); knots from a seeded draw.
RESAMPLE = """
import hashlib
import numpy as np
from ilc_fmi.fmu.controller import resample
rng = np.random.default_rng(11)
q, qd, qdd = (rng.normal(size=(50, 3)) for _ in range(3))
print(hashlib.sha256(np.concatenate(resample.hermite5(0.01, q, qd, qdd, np.arange(45) * 0.0137)).tobytes()).hexdigest())
"""


def _resampled(environment):
    completed = subprocess.run([sys.executable, "-c", RESAMPLE], capture_output=True, text=True, env=environment,
                               timeout=120, check=True)
    return completed.stdout.strip()


def test_the_baseline_environment_rounds_matrix_products_otherwise():
    if platform.machine() not in ("x86_64", "AMD64") or not __cpu_features__.get("FMA3"):
        pytest.skip("an x86-64 CPU with fused multiply-adds, whose OpenBLAS kernels use them")
    if os.environ.get("OPENBLAS_CORETYPE"):
        pytest.skip("this run names its OpenBLAS kernel itself (OPENBLAS_CORETYPE)")
    # Bit for bit twice on one machine; another BLAS kernel (fused multiply-adds or not) moves the last bits.
    assert _resampled(dict(os.environ)) == _resampled(dict(os.environ))
    assert _resampled(baseline_environment()) != _resampled(dict(os.environ))
