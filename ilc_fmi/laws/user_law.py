"""A user's learning law in the Python-backed controller: `law = "package.module:Class"`.

The interface, called by the controller FMU in the host's Python (the module must be importable
there: installed, or on PYTHONPATH):

    class MyLaw:
        def __init__(self, gains, dt):
            # gains: law.Gains of the trial's parameters (Kp, Kd, gamma, gamma_weight, tau_max,
            # q_filter_cutoff, learning_shift, tau_ilc_max); dt: the trial's sample period, s
        def next_tau_ilc(self, trial):
            # trial: the finished law.Trial, (N, n) arrays q_d, qd_d, tau_id, tau_ilc (what this
            # trial ran with), tau_fb, e and saturated (bool), N the samples of the trial, n the joints
            return ...  # the next trial's tau_ilc, (N, n), N.m, finite

A new instance serves each trial (made when initialisation ends, so that a law that cannot be
loaded stops the trial before it starts); what it returns is bounded by the joints' rated torque
as the shipped law's is, and written as the next trial's learning memory.

numpy only, so that the module can be bundled into the FMU as it is.
"""

import importlib
import inspect

import numpy as np

SHIPPED = "pd"


class LawError(ValueError):
    """A user's law that cannot be loaded or returned something unusable; the message names the law."""


def _class(spec):
    module_name, colon, class_name = spec.partition(":")
    absolute = all(part.isidentifier() for part in module_name.split("."))  # importlib refuses ".x" as no ImportError
    if not colon or not absolute or not class_name.isidentifier():
        raise LawError(f"law = {spec!r}: expected {SHIPPED!r} or \"package.module:Class\" (an absolute module name)")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise LawError(f"law = {spec!r}: cannot import {module_name}: {err}") from None
    found = getattr(module, class_name, None)
    if not inspect.isclass(found):
        raise LawError(f"law = {spec!r}: {module_name} has no class {class_name}")
    return found


def _check_signature(spec, function, arguments, where):
    try:
        inspect.signature(function).bind(*arguments)
    except TypeError as err:
        raise LawError(f"law = {spec!r}: {where} cannot be called as documented: {err}") from None


def load_law(spec, gains, dt):
    """An instance of the class `spec` names, made with (gains, dt), its next_tau_ilc checked to take a trial."""
    cls = _class(spec)
    _check_signature(spec, cls, (gains, dt), f"{cls.__name__}(gains, dt)")
    method = getattr(cls, "next_tau_ilc", None)
    if not callable(method):
        raise LawError(f"law = {spec!r}: {cls.__name__} has no method next_tau_ilc(self, trial)")
    _check_signature(spec, method, (None, None), f"{cls.__name__}.next_tau_ilc(self, trial)")
    try:
        return cls(gains, dt)
    except Exception as err:  # noqa: BLE001  (the user's code: any failure is reported as the law's)
        raise LawError(f"law = {spec!r}: {cls.__name__}(gains, dt) failed: {type(err).__name__}: {err}") from None


def next_tau_ilc(spec, instance, trial):
    """The user's next tau_ilc for a finished trial, checked: the trial's (N, n), finite; clipped to the rating."""
    trial.check_complete()
    try:
        found = instance.next_tau_ilc(trial)
    except Exception as err:  # noqa: BLE001  (the user's code)
        raise LawError(f"law = {spec!r}: next_tau_ilc failed: {type(err).__name__}: {err}") from None
    try:
        tau_ilc = np.array(found, dtype=float)
    except (TypeError, ValueError):
        raise LawError(f"law = {spec!r}: next_tau_ilc returned {type(found).__name__}, not an array") from None
    if tau_ilc.shape != trial.tau_ilc.shape:
        raise LawError(f"law = {spec!r}: next_tau_ilc returned shape {tau_ilc.shape}, expected "
                       f"{trial.tau_ilc.shape} (samples, joints)")
    bad = ~np.isfinite(tau_ilc)
    if bad.any():
        n, i = np.argwhere(bad)[0]
        raise LawError(f"law = {spec!r}: next_tau_ilc returned {tau_ilc[n, i]} at sample {n}, joint {i + 1}")
    bound = trial.gains.tau_ilc_max
    return tau_ilc if bound is None else np.clip(tau_ilc, -bound, bound)
