"""Trials of a scenario over fmpy's FMU2Slave, with the learning memory handed from trial to trial.

Coupling, the same as libcosim's fixed-step algorithm so that both masters give one answer:
at each communication point t_n both FMUs step over [t_n, t_n+1] from the values exchanged at
t_n (Jacobi); afterwards the outputs are copied to the connected inputs. The controller sees the
plant's q(t_n) and answers with tau_n, which the plant applies over the next interval: one
sample of computation delay, as on a real 1 kHz robot controller. Before the first step, the
plant's initial outputs reach the controller during initialisation, and the controller's first
torque reaches the plant.

Row n of a trial's record holds the plant's outputs at t_n and the controller's outputs for
sample n (read after the controller's step from t_n; for the last sample, after terminate).

Speed: each exchange reads every output of both FMUs once, into the record, and sets the inputs
from those values, so a step costs two fmi2DoStep, two fmi2GetReal and two fmi2SetReal calls.
The hot loop calls the FMUs' C functions directly, without fmpy's Python wrapper around each call.
"""

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference, fmi2Warning

from ..scenario.ssp import ScenarioError
from .fmu_log import fmu_log


class TrialFailed(Exception):
    """A trial that could not finish (an FMU reported an error, or the arm diverged)."""

    def __init__(self, trial, time, message):
        super().__init__(f"trial {trial} stopped at t = {time:.4f} s: {message}")
        self.trial, self.time, self.message = trial, time, message

    def naming(self, folder, shown):
        """This failure with the paths inside `folder` (a private one the FMUs were handed) shown as `shown`
        + their name, so that no message names a private temporary folder."""
        message = self.message
        for form in {Path(folder), Path(folder).resolve()}:
            message = message.replace(f"{form}{os.sep}", shown)
        return TrialFailed(self.trial, self.time, message)


class InstantiationFailed(ScenarioError):
    """An FMU of the scenario could not be loaded or instantiated; the message names it and says why."""


class _CallFailed(Exception):
    """An FMI call of one instance returned an error status."""

    def __init__(self, instance, error):
        super().__init__(str(error))
        self.instance = instance


@dataclass
class TrialRecord:
    trial: int
    time: np.ndarray  # (N,)
    plant: dict  # output name -> (N,) array
    controller: dict


class _Instance:
    """One FMU instance with its variables by name and fast typed access for the hot loop."""

    def __init__(self, unit):
        md = unit.model_description
        self.unit = unit
        fmu_log().own(unit.name)
        self.instantiated = False
        try:
            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unit.unzipdir),
                                 modelIdentifier=md.coSimulation.modelIdentifier, instanceName=unit.name)
            self.fmu.instantiate(callbacks=fmu_log().callbacks, loggingOn=True)  # errors reach the logger only then
        except Exception as err:  # fmpy raises OSError for a binary it cannot load, Exception for a failed instantiate
            why = fmu_log().last(unit.name) or str(err).splitlines()[0]
            fmu_log().release(unit.name)
            raise InstantiationFailed(f"{unit.member}: cannot instantiate {unit.name!r}: {why}") from None
        self.instantiated = True
        self.outputs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]

    def set(self, values):
        """Set variables by name, grouped by type (through `call`, so that errors name the instance)."""
        variables = self.unit.variables
        by_type = {}
        for name, value in values.items():
            variable = variables[name]
            by_type.setdefault(variable.type, ([], []))
            by_type[variable.type][0].append(variable.valueReference)
            by_type[variable.type][1].append(value)
        for type_, (vrs, vals) in by_type.items():
            self.call(f"set{type_}", vrs, vals)

    def call(self, method, *args, **kwargs):
        """An fmpy FMU2Slave method; a failing status raises _CallFailed naming this instance."""
        try:
            return getattr(self.fmu, method)(*args, **kwargs)
        except FMICallException as err:
            raise _CallFailed(self, err) from None

    def do_step(self, time, step_size):
        _check(self, self.fmu.dll.fmi2DoStep(self.fmu.component, time, step_size, fmi2True), "fmi2DoStep")

    def clear_messages(self):
        fmu_log().own(self.unit.name)

    def last_message(self):
        return fmu_log().last(self.unit.name)

    def free(self):
        if self.instantiated:
            self.fmu.freeInstance()
            self.instantiated = False
            fmu_log().release(self.unit.name)


class _Port:
    """Reals of one instance moved in one FMI call, through a preallocated buffer and its numpy view."""

    def __init__(self, instance, names):
        self.instance = instance
        self.component = instance.fmu.component
        self._get, self._set = instance.fmu.dll.fmi2GetReal, instance.fmu.dll.fmi2SetReal
        self.vrs = (fmi2ValueReference * len(names))(*(instance.unit.variables[n].valueReference for n in names))
        self.values = (fmi2Real * len(names))()
        self.view = np.ctypeslib.as_array(self.values)

    def read(self, row):
        """Get the values and copy them to `row`."""
        _check(self.instance, self._get(self.component, self.vrs, len(self.vrs), self.values), "fmi2GetReal")
        row[:] = self.view

    def set(self):
        _check(self.instance, self._set(self.component, self.vrs, len(self.vrs), self.values), "fmi2SetReal")


def _check(instance, status, function):
    if status > fmi2Warning:
        raise _CallFailed(instance, FMICallException(function=function, status=status))


# The plant's outputs are checked for non-finite values in blocks of steps (the check costs as much as an
# FMI call); a plant that reports a non-finite value is stopped within this many steps, at the first one.
FINITE_CHECK_EVERY = 32


def _check_finite(trial, time, plant_rec, start, stop):
    block = plant_rec[start:stop]
    if not np.isfinite(block).all():
        first = start + int(np.argmax(~np.isfinite(block).all(axis=1)))
        raise TrialFailed(trial, time[first], "the plant's outputs are not finite")


class Master:
    """Runs trials of a loaded scenario; instantiates each FMU once and resets it between trials."""

    def __init__(self, scenario, time):
        self.scenario = scenario
        self.time = np.asarray(time)
        self.plant = _Instance(scenario.units["plant"])
        try:
            self.controller = _Instance(scenario.units["controller"])
        except InstantiationFailed:
            self.plant.free()
            raise
        self.instances = {"plant": self.plant, "controller": self.controller}
        self._outputs = [_Port(inst, [v.name for v in inst.outputs]) for inst in (self.plant, self.controller)]
        self._inputs = []  # (input port, 0 = plant / 1 = controller, positions of its sources in the outputs)
        for source, target in ((self.plant, self.controller), (self.controller, self.plant)):
            pairs = [(c.start_connector, c.end_connector) for c in scenario.system.connections
                     if c.start_element == source.unit.name and c.end_element == target.unit.name]
            names = [v.name for v in source.outputs]
            self._inputs.append((_Port(target, [b for _, b in pairs]), int(source is self.controller),
                                 np.array([names.index(a) for a, _ in pairs], dtype=int)))
        self._first_trial = True

    def close(self):
        for instance in self.instances.values():
            instance.free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _exchange(self, rows):
        """Read every output into `rows` (plant, controller), then copy them to the connected inputs."""
        for port, row in zip(self._outputs, rows):
            port.read(row)
        for port, source, positions in self._inputs:
            port.view[:] = rows[source][positions]  # fancy indexing: a quarter of np.take(out=)'s cost here
            port.set()

    def _start(self, trial, controller_parameters, rows, plant_parameters=None):
        if not self._first_trial:
            for inst in self.instances.values():
                inst.call("reset")
        self._first_trial = False
        settings = self.scenario.trials
        stop = float(self.time[-1])
        plant_values = dict(self.scenario.units["plant"].parameters, seed=settings.seed, trial=trial)
        plant_values.update(plant_parameters or {})
        controller_values = dict(self.scenario.units["controller"].parameters, trial=trial)
        controller_values.update(controller_parameters)
        for inst, values in ((self.plant, plant_values), (self.controller, controller_values)):
            inst.clear_messages()
            inst.call("setupExperiment", startTime=float(self.time[0]), stopTime=stop)
            inst.set(values)
            inst.call("enterInitializationMode")
        self._exchange(rows)
        for inst in self.instances.values():
            inst.call("exitInitializationMode")
        self._exchange(rows)

    def run_trial(self, trial, controller_parameters, progress=None, plant_parameters=None):
        """Run one trial; `controller_parameters` adds or overrides the controller's (memory paths),
        `plant_parameters` the plant's (a trial's initial state)."""
        time = self.time
        n = len(time)
        plant_rec = np.empty((n, len(self.plant.outputs)))
        ctrl_rec = np.empty((n, len(self.controller.outputs)))
        step = 0
        try:
            self._start(trial, controller_parameters, (plant_rec[0], ctrl_rec[0]), plant_parameters)
            points = time.tolist()
            report_every = max(1, n // 50)
            plant_step, controller_step, exchange = self.plant.do_step, self.controller.do_step, self._exchange
            for step in range(n - 1):
                if (step + 1) % FINITE_CHECK_EVERY == 0:  # rows step - 31 .. step
                    _check_finite(trial, time, plant_rec, step + 1 - FINITE_CHECK_EVERY, step + 1)
                t, h = points[step], points[step + 1] - points[step]
                plant_step(t, h)
                controller_step(t, h)
                exchange((plant_rec[step + 1], ctrl_rec[step]))
                if progress is not None and step % report_every == 0:
                    progress(step / (n - 1))
            step = n - 1
            _check_finite(trial, time, plant_rec, step - step % FINITE_CHECK_EVERY, n)  # the rows since the last
            for inst in (self.plant, self.controller):
                inst.call("terminate")
            self._outputs[1].read(ctrl_rec[step])
        except _CallFailed as err:
            failed = err.instance
            raise TrialFailed(trial, time[step], f"{failed.unit.name}: {failed.last_message() or err}") from None
        if progress is not None:
            progress(1.0)
        return TrialRecord(
            trial=trial,
            time=time,
            plant={v.name: plant_rec[:, i] for i, v in enumerate(self.plant.outputs)},
            controller={v.name: ctrl_rec[:, i] for i, v in enumerate(self.controller.outputs)},
        )
