"""Regression case files (TOML): what runs, on what inputs, which signals are compared and how closely.

    kind = "plant_cs" | "plant_me" | "controller" | "closed_loop"
    signals = ["q", "qd[2]"]       # output names; a bare stem means all its elements
    decimate = 10                  # keep every 10th sample in the reference (default 1)
    [tolerance]                    # every signal: |y - ref| <= max(abs, rel |ref|), widened by +-time s
    abs = 1e-9
    rel = 1e-8
    time = 0.0
    [tolerance.qd]                 # per stem or per name, overriding the keys it sets

    plant_cs, plant_me, controller:
    fmu = "my.fmu"                 # optional, relative to the case file (default: the project's build)
    stop_time = 1.5                # s, from 0
    step_size = 1e-3               # s (default: the FMU's DefaultExperiment stepSize)
    solver_tolerance = 1e-8        # plant_me only: CVode's relative tolerance
    [start_values]                 # parameters by name
    [inputs."tau[2]"]              # u(t) = constant + sum of steps + amplitude sin(2 pi frequency t + phase)
    constant = 20.0
    steps = [[0.3, 10.0]]          # (time s, change)
    amplitude = 5.0
    frequency = 2.0                # Hz
    phase_deg = 0.0

    closed_loop:
    scenario = "nominal"           # scenarios/<name>.toml, or a path to an .ssp relative to the case file
    trials = 2                     # the last one is compared
    [set]                          # settings over the scenario's, as `ilc-fmi simulate --set` takes them
    "plant.encoder_resolution" = 0.0

An input holds its value at each communication point over the following interval, in ME as in CS.
The reference of `cases/<name>.toml` is `references/<name>.csv` beside the cases folder.
"""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files.toml_file import read_toml

KINDS = ("plant_cs", "plant_me", "controller", "closed_loop")
COMMON_KEYS = {"kind", "description", "signals", "decimate", "tolerance"}
KIND_KEYS = {
    "plant_cs": {"fmu", "stop_time", "step_size", "start_values", "inputs"},
    "plant_me": {"fmu", "stop_time", "step_size", "start_values", "inputs", "solver_tolerance"},
    "controller": {"fmu", "stop_time", "step_size", "start_values", "inputs"},
    "closed_loop": {"scenario", "trials", "set"},
}
PROFILE_KEYS = {"constant", "steps", "amplitude", "frequency", "phase_deg"}
TOLERANCE_KEYS = ("abs", "rel", "time")
MAX_CASE_BYTES = 1 << 20
CASE_NAME = r"[A-Za-z0-9_][A-Za-z0-9_.-]*"  # a case's name, its file's stem: it names its reference and its plot


class CaseError(ValueError):
    """A case file that cannot be used (bad input); the message names the file and the problem."""


@dataclass(frozen=True)
class Tolerance:
    abs: float = 0.0
    rel: float = 0.0
    time: float = 0.0

    def __str__(self):
        return f"abs {self.abs:g}, rel {self.rel:g}, time {self.time:g} s"


@dataclass(frozen=True)
class Profile:
    constant: float = 0.0
    steps: tuple = ()  # ((time, change), ...)
    amplitude: float = 0.0
    frequency: float = 0.0
    phase_deg: float = 0.0

    def __call__(self, t, step_size):
        t = np.asarray(t, dtype=float)
        u = np.full(t.shape, self.constant) + self.amplitude * np.sin(
            2 * np.pi * self.frequency * t + np.radians(self.phase_deg))
        for when, change in self.steps:
            u += change * (t >= when - 1e-6 * step_size)  # a step on a grid point takes effect there
        return u


@dataclass
class Case:
    name: str
    path: Path
    kind: str
    signals: list  # as written: names or stems
    decimate: int = 1
    description: str = ""
    tolerance: Tolerance = field(default_factory=Tolerance)
    tolerance_overrides: dict = field(default_factory=dict)  # stem or name -> Tolerance
    fmu: Path | None = None
    stop_time: float = 0.0
    step_size: float | None = None
    solver_tolerance: float = 1e-8
    start_values: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)  # name -> Profile
    scenario: str = ""
    trials: int = 2
    overrides: dict = field(default_factory=dict)  # closed_loop: `--set` name -> text

    @property
    def reference_path(self):
        return self.path.parent.parent / "references" / f"{self.name}.csv"

    def tolerance_for(self, name):
        return self.tolerance_overrides.get(name, self.tolerance_overrides.get(name.split("[")[0], self.tolerance))


def _finite(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CaseError(f"{where}: needs a finite number, has {value!r}")
    return float(value)


def _number(value, where, positive=False):
    value = _finite(value, where)
    if value < 0 or (positive and value == 0):
        raise CaseError(f"{where}: must be {'> 0' if positive else '>= 0'}, is {value!r}")
    return value


def _setting_text(value, where):
    """A [set] value as the text `--set NAME=VALUE` would give (checked against the scenario when it runs)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(_finite(value, where))
    if isinstance(value, str):
        return value
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                 for v in value):
        return "[" + ", ".join(repr(_finite(v, where)) for v in value) + "]"
    raise CaseError(f"{where}: needs a number, a boolean, a string or a list of numbers, has {value!r}")


def _table(spec, key, where):
    value = spec.get(key, {})
    if not isinstance(value, dict):
        raise CaseError(f"{where}: [{key}] must be a table")
    return value


def _tolerance(table, base, where):
    unknown = set(table) - set(TOLERANCE_KEYS)
    if unknown:
        raise CaseError(f"{where}: unknown key(s) {sorted(unknown)} (expected {', '.join(TOLERANCE_KEYS)})")
    values = {key: _number(table[key], f"{where}.{key}") if key in table else getattr(base, key)
              for key in TOLERANCE_KEYS}
    return Tolerance(**values)


def _profile(name, table, where):
    where = f"{where}: [inputs.{name!r}]"
    if not isinstance(table, dict):
        raise CaseError(f"{where}: must be a table of {', '.join(sorted(PROFILE_KEYS))}")
    unknown = set(table) - PROFILE_KEYS
    if unknown:
        raise CaseError(f"{where}: unknown key(s) {sorted(unknown)}")
    steps = table.get("steps", [])
    if not isinstance(steps, list) or not all(isinstance(s, list) and len(s) == 2 for s in steps):
        raise CaseError(f"{where}.steps: needs a list of [time, change] pairs")
    values = {key: _finite(table[key], f"{where}.{key}") for key in ("constant", "amplitude", "phase_deg")
              if key in table}
    if "frequency" in table:
        values["frequency"] = _number(table["frequency"], f"{where}.frequency")
    steps = tuple((_number(t, f"{where}.steps time"), _finite(c, f"{where}.steps change")) for t, c in steps)
    return Profile(steps=steps, **values)


def load_case(path):
    """Read and check a case file; raise CaseError with a one-line message on any problem."""
    path = Path(path)
    if not re.fullmatch(CASE_NAME, path.stem):
        raise CaseError(f"{path}: a case file's name (it names the case's reference and plot) is a letter, digit "
                        "or _, then letters, digits, _, . and -")
    spec = read_toml(path, MAX_CASE_BYTES, CaseError)
    kind = spec.get("kind")
    if kind not in KINDS:
        raise CaseError(f"{path}: kind = {kind!r} is not one of {', '.join(KINDS)}")
    unknown = set(spec) - COMMON_KEYS - KIND_KEYS[kind]
    if unknown:
        raise CaseError(f"{path}: unknown key(s) {sorted(unknown)} for kind {kind!r}")
    signals = spec.get("signals")
    if not isinstance(signals, list) or not signals or not all(isinstance(s, str) for s in signals):
        raise CaseError(f"{path}: signals must be a non-empty list of output names")
    decimate = spec.get("decimate", 1)
    if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
        raise CaseError(f"{path}: decimate must be an integer >= 1, is {decimate!r}")

    tolerances = dict(_table(spec, "tolerance", str(path)))
    overrides = {key: tolerances.pop(key) for key in list(tolerances) if isinstance(tolerances[key], dict)}
    default = _tolerance(tolerances, Tolerance(), f"{path}: [tolerance]")
    case = Case(name=path.stem, path=path, kind=kind, signals=signals, decimate=decimate,
                description=str(spec.get("description", "")), tolerance=default,
                tolerance_overrides={key: _tolerance(table, default, f"{path}: [tolerance.{key}]")
                                     for key, table in overrides.items()})
    if kind == "closed_loop":
        scenario, trials = spec.get("scenario"), spec.get("trials", 2)
        if not isinstance(scenario, str) or not scenario:
            raise CaseError(f"{path}: scenario must name a scenario (e.g. \"nominal\") or an .ssp file")
        if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
            raise CaseError(f"{path}: trials must be an integer >= 1, is {trials!r}")
        case.scenario, case.trials = scenario, trials
        case.overrides = {name: _setting_text(value, f"{path}: [set] {name!r}")
                          for name, value in _table(spec, "set", str(path)).items()}
        return case

    if "fmu" in spec:
        if not isinstance(spec["fmu"], str):
            raise CaseError(f"{path}: fmu must be a path relative to the case file")
        case.fmu = path.parent / spec["fmu"]
    if "stop_time" not in spec:
        raise CaseError(f"{path}: needs stop_time (s)")
    case.stop_time = _number(spec["stop_time"], f"{path}: stop_time", positive=True)
    if "step_size" in spec:
        case.step_size = _number(spec["step_size"], f"{path}: step_size", positive=True)
    if "solver_tolerance" in spec:
        case.solver_tolerance = _number(spec["solver_tolerance"], f"{path}: solver_tolerance", positive=True)
    case.start_values = _table(spec, "start_values", str(path))
    case.inputs = {name: _profile(name, table, str(path)) for name, table in _table(spec, "inputs", str(path)).items()}
    return case
