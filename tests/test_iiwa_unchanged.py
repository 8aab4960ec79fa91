"""The iiwa as an arm file gives the numbers it gave as the project's built-in arm, bit for bit.

The figures below were recorded by `ilc-fmi simulate ellipse --trials 2` before the arm became an input
(when the iiwa's data were a JSON file and 7 was a constant of the code), with the library versions named
here and on the machine class named there (the CPU architecture, the widest SIMD path numpy's dispatch
runs on it and the kernel set its OpenBLAS runs); the same versions give the same numbers to the last bit
there. Other versions move the last bits of the reference (see docs/development.md), and another SIMD path
or BLAS kernel (AVX-512; OPENBLAS_CORETYPE=Sandybridge changes its digest here) moves them too, which the
encoder's quantisation turns into other trajectories from some trial on (docs/results.md gives the spread),
so elsewhere the test says why it does not apply.
"""

import hashlib
import json
import platform
import shutil
from pathlib import Path

import casadi
import numpy as np
import pytest
import scipy
from cpu_dispatch import blas_kernel, widest_target

from ilc_fmi.run.simulate import simulate

RECORDED_WITH = {"numpy": "2.4.6", "scipy": "1.17.1", "casadi": "3.8.2", "machine": "x86_64 X86_V3 Haswell"}
REFERENCE_SHA256 = "2b511b0ed827b275b99338320dc3553b6f62482d76e0eaf1717c9c74beecd10d"
MEMORY_SHA256 = {
    "tau_ilc_001.npy": "c4c51eaee21306e4453c8c6fb0a6983c143ca25d8fd03e03b71226a4f49f4842",
    "tau_ilc_002.npy": "a763b3f6a4bb9cbf81f24dbd4198f10043963c9ae083486f44a1deac98876bc4",
}
RMS_ALL_DEG = [1.8076986881215502, 1.0542688890067815]
MAX_ABS_ERROR_DEG = [
    [0.5049860942496806, 5.268883410509493, 0.30216458848235794, 3.297876632761542, 0.45013734245582815,
     0.7431197904944594, 0.8077748706962373],
    [0.41327658498499203, 2.922887468944449, 0.29938932317635614, 2.167366580730377, 0.3241517108818745,
     0.3853187762261629, 0.6273790324002976],
]
FLOOR_RMS_ALL_DEG = 0.0642274047112162


def _sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_ellipse_gives_the_numbers_of_the_built_in_iiwa(full_build, tmp_path):
    found = {"numpy": np.__version__, "scipy": scipy.__version__, "casadi": casadi.__version__,
             "machine": f"{platform.machine()} {widest_target()} {blas_kernel()}"}
    if found != RECORDED_WITH:
        pytest.skip(f"recorded with {RECORDED_WITH}, this Python has {found}: the last bits may differ")
    archive = shutil.copy(full_build["archive"]["ellipse"], tmp_path)
    summary = simulate(archive, out=tmp_path / "run", trials=2, echo=lambda line: None, plots=False,
                       signals=False)
    assert _sha256(Path(full_build["reference"])) == REFERENCE_SHA256
    assert {name: _sha256(tmp_path / "run" / name) for name in MEMORY_SHA256} == MEMORY_SHA256
    trials = json.loads((tmp_path / "run" / "summary.json").read_text())["trials"]
    assert [t["rms_all_deg"] for t in trials] == RMS_ALL_DEG
    assert [t["max_abs_error_deg"] for t in trials] == MAX_ABS_ERROR_DEG
    assert summary["floor"]["rms_all_deg"] == FLOOR_RMS_ALL_DEG
