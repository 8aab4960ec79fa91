"""The points of a sweep: every combination of its axes, each as the `--set` values of one run.

Points are the cartesian product of the grid axes (in the file's order, the last varying fastest),
times the zipped axes as one factor, times the random samples (the same samples in every cell, so
that cells compare on the same draws). Each point's values are checked against the scenario as
`--set` checks them, here, before anything runs, and each point gets the digest `simulate --resume`
compares: the archive's content and the values set over it.
"""

import copy
import itertools
import math
import tempfile
from dataclasses import dataclass

import numpy as np

from ..run.simulate import _run_digest
from ..scenario.catalog import parameters_used
from ..scenario.law_trust import check_scenario_law
from ..scenario.overrides import apply_overrides
from ..scenario.scenario import load_scenario
from ..scenario.ssp import ScenarioError
from .spec import SweepError


@dataclass
class Point:
    index: int
    values: dict  # axis name -> value, as in the sweep (a scale axis: the scale)
    overrides: dict  # --set name -> text, what the run gets
    digest: str = ""  # simulate's run digest of these values on this archive
    cell: tuple = ()  # the values of the grid and zip axes: points of one cell differ by random draws only

    @property
    def folder(self):
        return f"point_{self.index:04d}"


def text(value):
    """A value as `--set` takes it; floats round-trip exactly."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(text(v) for v in value) + "]"
    return str(value)


def combinations(sweep):
    """[(cell values, random values)] in run order, as {axis name: value} dicts."""
    grid = [a for a in sweep.axes if a.kind == "grid"]
    zipped = [a for a in sweep.axes if a.kind == "zip"]
    drawn = [a for a in sweep.axes if a.kind == "random"]
    factors = [[{a.name: v} for v in a.values] for a in grid]
    if zipped:
        factors.append([{a.name: a.values[i] for a in zipped} for i in range(len(zipped[0].values))])
    samples = _samples(drawn, sweep.random_count, sweep.random_seed) if drawn else [{}]
    cells = [dict(item for part in combo for item in part.items()) for combo in itertools.product(*factors)]
    return [(cell, sample) for cell in cells for sample in samples]


def _samples(axes, count, seed):
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(count):
        sample = {}
        for axis in axes:
            kind, arguments = axis.draw
            if kind == "uniform":
                sample[axis.name] = float(rng.uniform(arguments[0], arguments[1]))
            elif kind == "log_uniform":
                sample[axis.name] = float(math.exp(rng.uniform(math.log(arguments[0]), math.log(arguments[1]))))
            elif kind == "integers":
                sample[axis.name] = int(rng.integers(arguments[0], arguments[1], endpoint=True))
            else:
                sample[axis.name] = arguments[int(rng.integers(len(arguments)))]
        samples.append(sample)
    return samples


def plan(sweep, archive, trusted_laws=()):
    """The sweep's points on `archive`, each checked and with its digest; SweepError names the file and key. A
    point's law that is not shipped needs its module in `trusted_laws` or ILC_FMI_TRUSTED_LAWS (`law_trust`)."""
    keys = {axis.name: f"{axis.kind}.{axis.name!r}" for axis in sweep.axes}
    keys.update({name: f"set.{name!r}" for name in sweep.fixed})
    fixed = {name: text(value) for name, value in sweep.fixed.items()}
    if sweep.trials is not None:
        fixed["trials.count"] = str(sweep.trials)
        keys["trials.count"] = "trials"
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-plan-") as work:
        scenario = load_scenario(archive, work)
        pristine = scenario_state(scenario)
        _apply(scenario, fixed, keys, sweep.path)
        bases = {axis.name: _base_vector(scenario, axis, keys[axis.name], sweep.path)
                 for axis in sweep.axes if axis.scale_of}
        points = []
        for index, (cell, sample) in enumerate(combinations(sweep)):
            values = {name: (cell | sample)[name] for name in sweep.axis_names()}
            overrides = dict(fixed)
            for name, value in values.items():
                if name in bases:
                    if not (isinstance(value, (int, float)) and not isinstance(value, bool)):
                        raise SweepError(f"{sweep.path}: {keys[name]}: scale {value!r} is not a number")
                    overrides.update({element: text(float(value) * base) for element, base in bases[name].items()})
                else:
                    overrides[name] = text(value)
            restore_state(scenario, pristine)
            applied = _apply(scenario, overrides, _keys_of(overrides, keys, bases), sweep.path)
            check_scenario_law(scenario, trusted_laws, where=f"{sweep.path}: point {index} on {archive}")
            points.append(Point(index, values, overrides, _run_digest(scenario, applied),
                                tuple(cell[name] for name in sweep.axis_names() if name in cell)))
    return points


def _keys_of(overrides, keys, bases):
    """The sweep key each override comes from (a scale axis's elements: that axis)."""
    found = dict(keys)
    for axis_name, elements in bases.items():
        found.update({element: keys[axis_name] for element in elements})
    return {name: found.get(name, name) for name in overrides}


def _apply(scenario, overrides, keys, path):
    applied = {}
    for name, value in overrides.items():
        try:
            applied.update(apply_overrides(scenario, {name: value}))
        except ScenarioError as err:
            message = str(err).removeprefix(f"--set {name}={value}: ")
            raise SweepError(f"{path}: {keys.get(name, name)}: {message}") from None
    return applied


def _base_vector(scenario, axis, key, path):
    """{element: the scenario's value} of the vector a scale axis multiplies."""
    role, _, stem = axis.scale_of.partition(".")
    unit = scenario.units[role]
    used = parameters_used(unit)
    elements = {}
    for i in itertools.count(1):
        name = f"{stem}[{i}]"
        if name not in unit.variables:
            break
        elements[f"{role}.{name}"] = used[name]
    if not elements:
        raise SweepError(f"{path}: {key}: {axis.scale_of!r} is not a vector parameter of {unit.fmu.name} "
                         "(see ilc-fmi show)")
    if not all(isinstance(v, float) for v in elements.values()):
        raise SweepError(f"{path}: {key}: {axis.scale_of!r} is not a vector of reals")
    return elements


def scenario_state(scenario):
    """What values set over a loaded scenario change: its units' parameters and its trial settings."""
    return {role: dict(unit.parameters) for role, unit in scenario.units.items()}, copy.copy(scenario.trials)


def restore_state(scenario, state):
    parameters, trials = state
    for role, unit in scenario.units.items():
        unit.parameters.clear()
        unit.parameters.update(parameters[role])
    scenario.trials = copy.copy(trials)
