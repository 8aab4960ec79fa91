"""Group 1: forward and inverse dynamics, CasADi-generated C against Pinocchio's aba and rnea, per arm.

The same random states for both, the arm's default inertial set (the iiwa's: Drake). The C code is
generated and compiled here the way the plant FMU's is (flat SX functions, -O2 -ffp-contract=off), and
timed three ways: in a C loop (the function alone), through one ctypes call per evaluation, and as the
plant FMU's fmi2SetContinuousStates + fmi2GetDerivatives. Pinocchio is timed through its Python binding,
one call per evaluation, which is how a Python program uses it.
"""

import subprocess
import tempfile
import time
from ctypes import CDLL, POINTER, c_double, c_int, c_void_p
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model

from ilc_fmi.arm import load_arm
from ilc_fmi.arm.dynamics import dynamics_functions
from ilc_fmi.arm.parameters import parameter_vector
from ilc_fmi.fmu.codegen import forward_dynamics_function

from .common import pinocchio_model

# Times n evaluations of a generated function on consecutive rows of (q, qd, u) in C, no binding in between.
C_LOOP = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "bench_dynamics.h"
typedef int (*function)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
static double loop(function f, int n, const double *q, const double *qd, const double *u, const double *p,
                   double *out) {
    struct timespec a, b;
    int i;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (i = 0; i < n; i++) {
        const double *arg[4] = {q + JOINTS * i, qd + JOINTS * i, u + JOINTS * i, p};
        double *res[1] = {out + JOINTS * i};
        f(arg, res, 0, 0, 0);
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    return (b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec);
}
double time_forward_dynamics(int n, const double *q, const double *qd, const double *u, const double *p,
                             double *out) {
    return loop(bench_forward_dynamics, n, q, qd, u, p, out);
}
double time_rnea(int n, const double *q, const double *qd, const double *u, const double *p, double *out) {
    return loop(bench_rnea, n, q, qd, u, p, out);
}
"""


def _flat(function, name):
    inputs = function.sx_in()
    return ca.Function(name, inputs, function.call(inputs), function.name_in(), function.name_out())


def _compile(work, arm):
    generator = ca.CodeGenerator("bench_dynamics.c", {"with_header": True, "with_export": False, "verbose": False})
    generator.add(_flat(forward_dynamics_function(arm), "bench_forward_dynamics"))
    generator.add(_flat(dynamics_functions(arm)["rnea"], "bench_rnea"))
    generator.generate(str(work) + "/")
    (work / "loop.c").write_text(f"#define JOINTS {arm.n}\n" + C_LOOP)
    library = work / "bench_dynamics.so"
    subprocess.run(["cc", "-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-Wno-unused-parameter",
                    f"-I{work}", str(work / "loop.c"), str(work / "bench_dynamics.c"), "-o", str(library), "-lm"],
                   check=True)
    lib = CDLL(str(library))
    for name in ("time_forward_dynamics", "time_rnea"):
        getattr(lib, name).restype = c_double
        getattr(lib, name).argtypes = [c_int] + [POINTER(c_double)] * 5
    for name in ("bench_forward_dynamics", "bench_rnea"):
        getattr(lib, name).argtypes = [POINTER(c_void_p), POINTER(c_void_p), c_void_p, c_void_p, c_int]
    return lib


def _pointer(array):
    return array.ctypes.data_as(POINTER(c_double))


def _per_ctypes_call(function, q, qd, u, p, out):
    """One ctypes call per row; the argument pointers are plain addresses, set per call."""
    arg, res = (c_void_p * 4)(), (c_void_p * 1)()
    arg[3] = p.ctypes.data
    base = [a.ctypes.data for a in (q, qd, u, out)]
    row = q.shape[1] * q.itemsize
    start = time.perf_counter()
    for i in range(len(q)):
        offset = i * row
        arg[0], arg[1], arg[2], res[0] = base[0] + offset, base[1] + offset, base[2] + offset, base[3] + offset
        function(arg, res, None, None, 0)
    return (time.perf_counter() - start) / len(q) * 1e9


def _per_python_call(function, model, q, qd, u):
    data = model.createData()
    out = np.empty_like(q)
    start = time.perf_counter()
    for i in range(len(q)):
        out[i] = function(model, data, q[i], qd[i], u[i])
    return (time.perf_counter() - start) / len(q) * 1e9, out


def _fmu_derivatives(plant_fmu, work, q, qd):
    """ns per fmi2SetContinuousStates + fmi2GetDerivatives of the plant FMU (tau = 0), through fmpy."""
    unzipped = extract(str(plant_fmu), str(work / "plant"))
    description = read_model_description(unzipped)
    fmu = FMU2Model(guid=description.guid, unzipDirectory=unzipped,
                    modelIdentifier=description.modelExchange.modelIdentifier)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    n = q.shape[1]
    x, dx = np.zeros(2 * n), np.zeros(2 * n)
    start = time.perf_counter()
    for i in range(len(q)):
        x[:n], x[n:] = q[i], qd[i]
        fmu.setContinuousStates(_pointer(x), 2 * n)
        fmu.getDerivatives(_pointer(dx), 2 * n)
    ns = (time.perf_counter() - start) / len(q) * 1e9
    fmu.terminate()
    fmu.freeInstance()
    return ns


def random_states(arm, count, seed=1):
    """(q, qd, tau, qdd): `count` random states within the arm's limits (a continuous joint: -pi to pi)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(np.where(arm.continuous, -np.pi, arm.q_min), np.where(arm.continuous, np.pi, arm.q_max),
                    (count, arm.n))
    qd = rng.uniform(-arm.qd_max, arm.qd_max, (count, arm.n))
    tau = rng.uniform(-0.5 * arm.tau_max, 0.5 * arm.tau_max, (count, arm.n))
    qdd = rng.uniform(-5.0, 5.0, (count, arm.n))
    return q, qd, tau, qdd


def measure(arm, count, plant_fmu=None):
    """{"aba", "rnea": (C loop ns, ctypes call ns, Pinocchio ns, max rel. difference)}, and "fmi": ns per
    evaluation of the plant FMU's derivatives when `plant_fmu` is given."""
    arm = load_arm(arm)
    q, qd, tau, qdd = random_states(arm, count)
    p = parameter_vector(arm)
    model = pinocchio_model(p, arm)
    figures = {}
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-bench-") as tmp:
        work = Path(tmp)
        lib = _compile(work, arm)
        for key, u, timer, function, pin_function in (
            ("aba", tau, lib.time_forward_dynamics, lib.bench_forward_dynamics, pin.aba),
            ("rnea", qdd, lib.time_rnea, lib.bench_rnea, pin.rnea),
        ):
            out = np.zeros((count, arm.n))
            args = [np.ascontiguousarray(a) for a in (q, qd, u)] + [p]
            timer(count, *map(_pointer, args), _pointer(out))  # warm up
            c_loop = min(timer(count, *map(_pointer, args), _pointer(out)) for _ in range(5)) / count
            c_call = _per_ctypes_call(function, *args, out)
            pin_call, pin_out = _per_python_call(pin_function, model, q, qd, u)
            difference = np.max(np.abs(pin_out - out) / np.maximum(1.0, np.abs(pin_out)))
            figures[key] = (c_loop, c_call, pin_call, difference)
        if plant_fmu is not None:
            figures["fmi"] = _fmu_derivatives(plant_fmu, work, q, qd)
    return figures


LABELS = {"aba": "forward dynamics (aba)", "rnea": "inverse dynamics (rnea)"}


def run(plant_fmu, count=10_000, arm="iiwa14", echo=print):
    arm = load_arm(arm)
    figures = measure(arm, count, plant_fmu)
    echo(f"## 1. Dynamics of {arm.name} ({arm.n} joints): generated C vs Pinocchio, {count} random states "
         f"({arm.default_set} set)")
    echo("| | generated C, C loop | generated C, ctypes call | Pinocchio, Python call | Pinocchio / C loop "
         "| Pinocchio / ctypes call | max rel. difference |")
    echo("|---|---:|---:|---:|---:|---:|---:|")
    for key, label in LABELS.items():
        c_loop, c_call, pin_call, difference = figures[key]
        echo(f"| {label} | {c_loop:.0f} ns | {c_call:.0f} ns | {pin_call:.0f} ns | {pin_call / c_loop:.2f} "
             f"| {pin_call / c_call:.2f} | {difference:.1e} |")
    fmi = figures["fmi"]
    echo(f"plant FMU, fmi2SetContinuousStates + fmi2GetDerivatives through fmpy: {fmi:.0f} ns per evaluation "
         f"({fmi / figures['aba'][0]:.1f}x the C loop)")
    echo("")
    return figures
