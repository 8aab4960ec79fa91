"""Running a case: the FMU or scenario it names, on its inputs, giving the full-rate outputs it compares."""

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from ..build import BUILD_DIR, SCENARIO_DIR, build_all, build_reference
from ..fmu.controller import build_controller_fmu
from ..fmu.plant import build_plant_fmu
from ..run.fmu_log import fmu_log
from ..run.master import Master, TrialFailed
from ..scenario.initial_state import trial_start
from ..scenario.overrides import apply_overrides
from ..scenario.scenario import load_scenario
from ..scenario.scenario_source import REFERENCE
from ..scenario.ssp import ScenarioError
from ..task.reference_file import read_reference
from .cases import CaseError

INSTANCE = "regress"


class RunFailed(RuntimeError):
    """The FMU or the scenario did not run to the end; the case fails with this message."""


class Artifacts:
    """The FMUs and scenario archives the cases run on: given, or built into `build_dir` on first use."""

    def __init__(self, build_dir=BUILD_DIR, plant=None, controller=None, archives=None):
        self.build_dir = Path(build_dir)
        self._plant, self._controller = plant, controller
        self._archives = dict(archives or {})

    def plant(self):
        if self._plant is None:
            self._plant = build_plant_fmu(self.build_dir)
        return Path(self._plant)

    def controller(self):
        if self._controller is None:
            self._controller = build_controller_fmu(self.build_dir, build_reference(self.build_dir, echo=_quiet))
        return Path(self._controller)

    def archive(self, name):
        if name not in self._archives:
            source = SCENARIO_DIR / f"{name}.toml"
            if not source.is_file():
                raise CaseError(f"scenario {name!r}: no {source.name} in {SCENARIO_DIR.name}/")
            # build_scenario writes the archive beside its source: build from a copy in the build folder.
            copy = self.build_dir / "regress-scenarios" / source.name
            copy.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, copy)
            self._archives[name] = build_all(self.build_dir, [copy], echo=_quiet)["scenarios"][0]
        return Path(self._archives[name])


def _quiet(_line):
    pass


@dataclass
class Run:
    time: np.ndarray  # (N,)
    signals: dict  # name -> (N,) array


def run_case(case, artifacts, workdir):
    """Run `case` in the scratch folder `workdir`; raise CaseError for bad input, RunFailed if it stops."""
    workdir = Path(workdir)
    if case.kind == "closed_loop":
        return _closed_loop(case, artifacts, workdir)
    fmu = case.fmu or (artifacts.controller() if case.kind == "controller" else artifacts.plant())
    if not Path(fmu).exists():
        raise CaseError(f"{case.path}: fmu {fmu} does not exist")
    unzipdir = Path(fmu) if Path(fmu).is_dir() else Path(extract(str(fmu), str(workdir / "fmu")))
    md = read_model_description(str(unzipdir))
    variables = {v.name: v for v in md.modelVariables}
    for name in case.start_values:
        if name not in variables or variables[name].causality not in ("parameter", "input"):
            raise CaseError(f"{case.path}: start_values: {name!r} is not a parameter of {md.modelName}")
    for name in case.inputs:
        if name not in variables or variables[name].causality != "input" or variables[name].type != "Real":
            raise CaseError(f"{case.path}: inputs: {name!r} is not a Real input of {md.modelName}")
    step = case.step_size or float(md.defaultExperiment.stepSize)
    time = np.arange(int(np.floor(case.stop_time / step + 1e-9)) + 1) * step
    inputs = {name: profile(time, step) for name, profile in case.inputs.items()}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    if case.kind == "plant_me":
        return Run(time, _model_exchange(case, unzipdir, time, inputs, outputs))
    try:
        signals = _co_simulation(md, unzipdir, variables, case.start_values, time, inputs, outputs,
                                 read_after_step=case.kind == "controller")
    except FMICallException as err:
        raise RunFailed(f"{md.modelName}: {fmu_log().last(INSTANCE) or err}") from None
    finally:
        fmu_log().release(INSTANCE)
    return Run(time, signals)


def _set(fmu, variables, values):
    setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean, "String": fmu.setString}
    for name, value in values.items():
        variable = variables[name]
        setters[variable.type]([variable.valueReference], [value])


def _co_simulation(md, unzipdir, variables, start_values, time, inputs, outputs, read_after_step):
    """A fixed-step co-simulation. Row n holds the outputs at t_n (plant), or, with `read_after_step`,
    those of the step from t_n on the inputs at t_n (the controller computes sample n in that step)."""
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=INSTANCE)
    out_vrs = [variables[name].valueReference for name in outputs]
    in_vrs = [variables[name].valueReference for name in inputs]
    u = np.column_stack(list(inputs.values())) if inputs else np.empty((len(time), 0))
    rows = np.empty((len(time), len(outputs)))
    fmu_log().own(INSTANCE)
    fmu.instantiate(callbacks=fmu_log().callbacks, loggingOn=True)  # errors reach the logger only then
    try:
        fmu.setupExperiment(startTime=float(time[0]), stopTime=float(time[-1]))
        _set(fmu, variables, start_values)
        fmu.enterInitializationMode()
        fmu.setReal(in_vrs, list(u[0]))
        fmu.exitInitializationMode()
        for n, t in enumerate(time):
            fmu.setReal(in_vrs, list(u[n]))
            if not read_after_step:
                rows[n] = fmu.getReal(out_vrs)
                if n == len(time) - 1:
                    break
            fmu.doStep(currentCommunicationPoint=float(t), communicationStepSize=float(time[1] - time[0]))
            if read_after_step:
                rows[n] = fmu.getReal(out_vrs)
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return {name: rows[:, i] for i, name in enumerate(outputs)}


def _model_exchange(case, unzipdir, time, inputs, outputs):
    """fmpy's ME loop with CVode. Inputs are held over each sample interval as in CS; a change of value
    is given to fmpy as a pair of points at one time, which it treats as an input event (CVode restarts)."""
    names = list(inputs)
    signal = None
    if names:
        u = np.column_stack([inputs[n] for n in names])
        changed = set((np.flatnonzero(np.any(u[1:] != u[:-1], axis=1)) + 1).tolist())
        points = [(n, m) for n in range(len(time)) for m in ((n - 1, n) if n in changed else (n,))]
        signal = np.zeros(len(points), dtype=[("time", float)] + [(n, float) for n in names])
        signal["time"] = [time[n] for n, _ in points]
        for i, name in enumerate(names):
            signal[name] = [u[m, i] for _, m in points]
    try:
        result = simulate_fmu(str(unzipdir), fmi_type="ModelExchange", solver="CVode",
                              relative_tolerance=case.solver_tolerance, start_time=float(time[0]),
                              stop_time=float(time[-1]), output_interval=float(time[1] - time[0]),
                              start_values=dict(case.start_values), input=signal,
                              output=outputs, record_events=False, validate=False)
    except (RuntimeError, FMICallException) as err:  # CVode and FMU failures
        raise RunFailed(str(err).splitlines()[0]) from None
    if len(result) != len(time):
        raise RunFailed(f"fmpy returned {len(result)} samples, expected {len(time)}")
    return {name: np.asarray(result[name], dtype=float) for name in outputs}


def _closed_loop(case, artifacts, workdir):
    archive = Path(case.scenario)
    archive = case.path.parent / archive if archive.suffix == ".ssp" else artifacts.archive(case.scenario)
    if not archive.is_file():
        raise CaseError(f"{case.path}: scenario archive {archive} does not exist")
    try:
        scenario = load_scenario(archive, workdir / "scenario")
    except ScenarioError as err:
        raise CaseError(str(err)) from None
    try:
        apply_overrides(scenario, case.overrides)
    except ScenarioError as err:
        raise CaseError(f"{case.path}: [set] {err}") from None
    reference_path = scenario.root / REFERENCE
    reference = read_reference(reference_path)
    with Master(scenario, reference.time) as master:
        for k in range(case.trials):
            memory = {"memory_in": str(workdir / f"tau_ilc_{k:03d}.npy") if k else "",
                      "memory_out": str(workdir / f"tau_ilc_{k + 1:03d}.npy") if k < case.trials - 1 else ""}
            try:
                record = master.run_trial(k, dict(memory, reference=str(reference_path)), None,
                                          trial_start(scenario, reference, memory["memory_in"]))
            except TrialFailed as err:
                raise RunFailed(str(err)) from None
    return Run(reference.time, dict(record.plant, **record.controller))
