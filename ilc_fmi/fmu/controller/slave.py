"""The FMI 2.0 Co-Simulation slave of `ilc_controller.fmu` (pythonfmu), wrapping the learning law.

This file is the FMU's script: it runs from the FMU's resources folder, beside the bundled
package `ilc_controller_lib` (law, memory, reference reader), `model.json` (the variable table
it shares with the native controller FMU, their units and the build's identity), `rnea.casadi`
(the nominal inverse dynamics as a serialized CasADi Function) and `reference.csv` (the default
reference). It needs numpy, scipy and casadi, not ilc_fmi.

Coupling and time:
- the first do_step(0, h) fixes the trial's communication step h; on the reference's sample period
  dt (to 1e-5 relative, room for masters that step in whole nanoseconds) the trial runs on the
  reference itself; on another h the reference is resampled onto t_n = n h (`resample`: a quintic
  Hermite spline through q_d, qd_d, qdd_d, whose derivatives keep the three consistent) and tau_id
  computed there. Sample 0 (t = 0) is the same on every grid, so initialisation needs no step;
- later steps must have the same h, start on the grid t = n h (within 0.05 h) with 0 <= n < N;
  any other is refused: an error message and fmi2Discard (do_step returns False), since pythonfmu
  turns every exception into fmi2Fatal and the refused step leaves the instance usable;
- before do_step(t_n) the inputs q, qd hold the measurement at t_n; do_step computes sample n
  (e, tau_fb, tau = tau_ilc + tau_id + tau_fb) and sets the outputs, which the plant applies
  during the next interval: one sample of computation delay, like a sampled controller;
- leaving initialisation mode computes sample 0 from the inputs, so the first interval has a
  torque; so does reading an output in initialisation mode (the outputs are initial unknowns), from
  the parameters and inputs set so far (a parameter set later makes the trial again); terminate
  computes the sample at the final time if no step did, then (with `memory_out` set) writes the
  next trial's tau_ilc on the trial's grid, which needs every sample computed; a memory_in of
  another length than the trial's grid is refused at the first step;
- tau_id is computed once, for the whole reference, when initialisation mode ends (Remark 1), or
  at the first step on another grid; the last few of each are reused by later trials in the process.

Parameters: the gains and options of `law`; the learning memory (`trial`, `memory_in`,
`memory_out`, format in `memory`); the reference file; and the controller's nominal model as
`nominal.<name>` for every physical parameter of the plant FMU (same names, e.g.
`nominal.mass[1]`, `nominal.armature[3]`, `nominal.gravity_z`), starting at the Drake rigid-body
set without armature and friction; and `law`, the update between trials: `pd` (eq. 6 and its options),
`norm-optimal` (`norm_optimal`, with its norm_optimal_* parameters and the Jacobians of the nominal model,
`rnea_jacobians.casadi`) or a user's class as `package.module:Class` (`user_law`). They are read when
initialisation mode ends.

Errors (bad parameters or memory) end the call with fmi2Fatal, refused steps with fmi2Discard; the
one-line message goes to the FMI logger, which hosts only hear with logging on.

fmi2Reset is supported: pythonfmu re-creates this object, so every variable returns to its
start value and the parameters set before the next initialisation are used.
"""

import collections
import ctypes
import functools
import json
import os
import sys
from pathlib import Path

from pythonfmu import (
    Boolean,
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status


def _missing_module(err):
    """The one-line message for a package the host's Python lacks: which module, which Python searched."""
    return (
        f"ilc_controller.fmu needs the Python module '{err.name}', which the Python running it does not have "
        f"(Python {sys.version.split()[0]} at {sys.prefix}, searched {os.pathsep.join(p for p in sys.path if p)}); "
        "install numpy, scipy and casadi (resources/requirements.txt) there, or point PYTHONPATH at them"
    )


try:
    import casadi as ca
    import numpy as np
    from ilc_controller_lib.files.regular import read_regular_file
    from ilc_controller_lib.fmu.controller import memory, resample
    from ilc_controller_lib.laws import law, linear_model, norm_optimal, user_law
    from ilc_controller_lib.task import reference_file
except ModuleNotFoundError as _err:
    # pythonfmu logs this only when logging is on; stderr reaches the user of a C host either way.
    print(_missing_module(_err), file=sys.stderr, flush=True)
    raise ModuleNotFoundError(_missing_module(_err), name=_err.name) from None


# Masters with integer clocks round the step: libcosim steps whole nanoseconds, 8.4e-7 relative off the
# paper's 9.8/9664 s, and drifts 0.008 samples over a trial. Both stay far below half a sample.
STEP_TOLERANCE = 1e-5  # relative, on the communication step size
GRID_TOLERANCE = 0.05  # in samples, on the communication point


class _Kept:
    """The last few values this process computed, by what they were computed from. A few, not one: a run
    alternates trial 0's nominal model with the floor trial's (the plant's own), and a sweep's points too."""

    def __init__(self, size=4):
        self._values, self._size = collections.OrderedDict(), size

    def get(self, key, make):
        if key is None:
            return make()
        if key in self._values:
            self._values.move_to_end(key)
        else:
            self._values[key] = make()
            while len(self._values) > self._size:
                self._values.popitem(last=False)
        return self._values[key]


# What the reference and tau_id were computed from -> both; that and the step -> q_d, qd_d and tau_id
# resampled onto the step's grid; that, the step and the law's model -> the norm-optimal law's linearised arm.
_INITIALISATIONS, _GRIDS, _MODELS = _Kept(), _Kept(), _Kept()


class _Refused(Exception):
    """A communication step the controller does not take; the message says why."""


def _read_memory_of_any_grid(path, n_joints):
    """A learning memory checked as memory.read_memory does, of any length: the grid is known at the first step."""
    try:
        rows = len(np.load(path, mmap_mode="r", allow_pickle=False))
    except Exception:  # read_memory below says what is wrong with the file
        rows = 0
    tau_ilc = memory.read_memory(path, rows, n_joints)
    if len(tau_ilc) == 0:
        raise memory.LearningMemoryError(f"{path}: learning memory has no samples")
    return tau_ilc


def _first_row(tau_ilc, n):
    """tau_ilc's sample 0 (t = 0, the same on every grid) in an (n, joints) array: sample 0 before the grid is
    known."""
    first = np.zeros((n, tau_ilc.shape[1]))
    first[0] = tau_ilc[0]
    return first


_EXIT_HOOKS = set()  # the FMU binaries whose interpreter shutdown is registered to run before C++ exit destructors


def _finalize_python_before_exit_destructors(resources):
    """In a host that is not Python, make pythonfmu shut its interpreter down before C++ exit destructors run.

    pythonfmu 0.7.0 starts Python itself in such a host and stops it (Py_Finalize) from the destructor
    of a static object of its binary, which exit() runs in reverse order of construction: after the
    destructors of every C++ extension module loaded later. scipy's `_uarray` (scipy.fft, imported by
    scipy.signal) holds the exception type BackendNotImplementedError in a static reference that its
    destructor releases without clearing; Py_Finalize then frees the module, which releases it again,
    and the interpreter goes on using the freed type: heap corruption, exit 134 or 139, any pythonfmu
    FMU that imports scipy.signal (one run in ten to one in four, also a minimal one). Registering
    pythonfmu's own shutdown function `finalizePythonInterpreter` with the C library's exit handlers
    now, after those modules were loaded, runs it before their destructors (exit handlers run last
    in, first out): Python then stops as in a Python program, with every extension still intact, and
    pythonfmu's later call finds nothing left to do. The binary stays loaded until exit, which keeps
    the registered address valid: the handle opened here is never closed (and the binary defines
    unique C++ symbols, which make the loader keep it anyway). In a Python host pythonfmu never
    started the interpreter, and the call at exit only joins its idle thread.
    """
    if sys.platform != "linux":
        return  # win64: pythonfmu stops Python in DllMain, with another order; untested here
    binary = (Path(resources).parent / "binaries" / "linux64" / "ilc_controller.so").resolve()
    if binary in _EXIT_HOOKS:
        return
    try:
        # RTLD_NOLOAD: the copy the host loaded, never a second one.
        library = ctypes.CDLL(str(binary), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        shutdown = ctypes.cast(library.finalizePythonInterpreter, ctypes.c_void_p)
        libc = ctypes.CDLL(None)
        libc.__cxa_atexit.argtypes = (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
        registered = libc.__cxa_atexit(shutdown, None, None) == 0
    except (OSError, AttributeError):
        registered = False  # a binary loaded from elsewhere, or not pythonfmu's: leave it as it is
    if registered:
        _EXIT_HOOKS.add(binary)


def _reports_errors(method):
    """An error leaves the slave as an exception; pythonfmu logs its message and returns fmi2Fatal.

    pythonfmu 0.7.0 releases its references to the instance, its class and its log queue when
    it handles the exception, and again in fmi2FreeInstance. One extra reference to each, taken
    here, keeps that second release from freeing objects still in use, which crashes the host
    later. (If pythonfmu stops releasing twice, this leaks three objects per failed instance.)
    """

    @functools.wraps(method)
    def wrapper(self, *args):
        try:
            return method(self, *args)
        except Exception:
            for obj in (self, type(self), self.log_queue):
                ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
            raise

    return wrapper


class _Real(Real):
    """A Real with unit and min attributes, which pythonfmu's Real does not write, and its start written with
    17 significant digits (pythonfmu's 16 may round it: q_d(0) of a reference)."""

    def __init__(self, name, unit, minimum=None, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit
        self.minimum = minimum

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        if self.start is not None:
            node.find("Real").set("start", repr(float(self.start)))
        if self.minimum is not None:
            node.find("Real").set("min", repr(self.minimum))
        return node


class IlcController(Fmi2Slave):
    description = (
        "Learning feedforward controller for a serial arm: tau = tau_ilc + tau_id + tau_fb, "
        "tau_fb = Kp e + Kd de, tau_ilc' = tau_ilc + gamma tau_fb between trials"
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _finalize_python_before_exit_destructors(self.resources)
        # Read per instance: another build of this FMU in the same process shares the module.
        self.model_data = json.loads((Path(self.resources) / "model.json").read_text())
        self.modelName = "ilc_controller"
        self.guid = self.model_data["guid"]
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=self.model_data["reference_duration"], step_size=self.model_data["reference_dt"]
        )
        # The variable table of both controller FMUs (ilc_fmi.fmu.controller.variables), in the order of the value
        # references, which pythonfmu gives in the order of registration.
        variables = self.model_data["variables"]
        start = {v["name"]: v["start"] for v in variables}
        self.n_joints = N = self.model_data["n_joints"]  # noqa: N806 (the arm's, as the variable table has it)

        def joints(stem):
            return np.array([start[f"{stem}[{i + 1}]"] for i in range(N)], dtype=float)

        # The inputs and outputs are rows of one array and the first variables, so their value references
        # index it directly and get_real / set_real move them in one numpy operation.
        self._signals = np.zeros((7, N))  # the seven signals q, qd, tau, tau_id, tau_fb, tau_ilc, e
        self.q, self.qd, self.tau, self.tau_id, self.tau_fb, self.tau_ilc, self.e = self._signals
        self._flat_signals = self._signals.reshape(-1)
        self._inputs_end = 2 * N  # q and qd, the inputs, come first
        self.q[:], self.qd[:] = joints("q"), joints("qd")
        self.Kp, self.Kd, self.gamma_weight, self.tau_max = (joints(s) for s in ("Kp", "Kd", "gamma_weight", "tau_max"))
        self.norm_optimal_qe, self.norm_optimal_r, self.norm_optimal_armature = (
            joints(s) for s in ("norm_optimal_qe", "norm_optimal_r", "norm_optimal_armature"))
        for name in ("gamma", "q_filter_cutoff", "learning_shift", "tau_saturation", "reference", "memory_in",
                     "memory_out", "trial", "law", "norm_optimal_velocity_from_position",
                     "norm_optimal_settled_start"):
            setattr(self, name, start[name])
        self._nominal_names = [v["name"] for v in variables if v["name"].startswith("nominal.")]
        self.p_nominal = np.array([start[name] for name in self._nominal_names], dtype=float)
        self._trial = None  # law.Trial, from the end of initialisation mode
        self._initialising = False  # in initialisation mode: reading an output computes sample 0
        self._prepared = None  # the trial made from the parameters as they are, in initialisation mode
        self._gains = None  # law.Gains, from the end of initialisation mode
        self._user_law = None  # an instance of the user's law (`law` = package.module:Class), or None for pd
        self._tau_ilc_in = None  # the memory read, on the grid of the trial that wrote it
        self._step = None  # the trial's fixed communication step, from its first do_step
        self._reference = None  # the reference and its tau_id, from the end of initialisation mode
        self._initialisation = None  # what the reference and tau_id were computed from (the kept values' key)
        self._time = 0.0
        for variable in variables:
            self._register(variable)

    def _register(self, variable):
        """Register one variable of the table, read and written where this object holds it: an element of a
        per-joint array (`Kp[3]`, the signals' rows), of p_nominal (`nominal.*`), or the attribute itself."""
        name = variable["name"]
        stem, _, index = name.partition("[")
        if name.startswith("nominal."):
            array, i = self.p_nominal, self._nominal_names.index(name)
        elif index:
            array, i = getattr(self, stem), int(index[:-1]) - 1
        else:
            array = None
        access = {} if array is None else dict(getter=lambda: array[i], setter=lambda v: array.__setitem__(i, v))
        kind = {"Real": _Real, "Integer": Integer, "Boolean": Boolean, "String": String}[variable["type"]]
        args = (name, variable["unit"], variable["min"]) if kind is _Real else (name,)
        initial = {} if variable["initial"] is None else dict(initial=Fmi2Initial[variable["initial"]])
        self.register_variable(kind(
            *args, description=variable["description"], causality=Fmi2Causality[variable["causality"]],
            variability=Fmi2Variability[variable["variability"]], **initial, **access,
        ))

    def _check_access(self, vrs, setting):
        """Refuse value references this FMU does not have and, once initialisation has ended, setting
        anything but an input (every parameter here is fixed; outputs are never set)."""
        for vr in vrs:
            variable = self.vars.get(vr)
            if variable is None:  # pythonfmu hands references as C ints: 4294967295 arrives as -1
                raise ValueError(f"value reference {vr % 2**32} is not a variable of {self.modelName}")
            if setting and variable.causality == Fmi2Causality.output:
                raise ValueError(f"{variable.name} is an output: it cannot be set")
            if setting and self._trial is not None and variable.causality != Fmi2Causality.input:
                raise ValueError(f"{variable.name} is a fixed parameter: it can be set only before "
                                 "initialisation mode ends")

    @_reports_errors
    def get_real(self, vrs):
        if self._initialising and any(self._inputs_end <= vr < self._flat_signals.size for vr in vrs):
            self._compute(0, self._prepared_trial())
        if vrs and min(vrs) >= 0 and max(vrs) < self._flat_signals.size:  # inputs and outputs: one indexing
            return self._flat_signals[vrs].tolist()
        self._check_access(vrs, setting=False)
        return super().get_real(vrs)

    @_reports_errors
    def set_real(self, vrs, values):
        if vrs and min(vrs) >= 0 and max(vrs) < self._inputs_end:
            self._flat_signals[vrs] = values
        else:
            self._check_access(vrs, setting=True)
            super().set_real(vrs, values)
            self._prepared = None

    def _checked(name):
        """pythonfmu's typed getter or setter `name`, behind _check_access."""
        method = getattr(Fmi2Slave, name)

        @_reports_errors
        def checked(self, vrs, *values):
            setting = name.startswith("set")
            self._check_access(vrs, setting)
            if setting:
                self._prepared = None
            return method(self, vrs, *values)

        return checked

    get_integer, set_integer = _checked("get_integer"), _checked("set_integer")
    get_boolean, set_boolean = _checked("get_boolean"), _checked("set_boolean")
    get_string, set_string = _checked("get_string"), _checked("set_string")

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        root.attrib.pop("generationDateAndTime")  # optional in FMI 2.0; keeps the build reproducible
        units = root.makeelement("UnitDefinitions", {})
        used = sorted({v.unit for v in self.vars.values() if isinstance(v, _Real)})
        for name in used:
            unit = units.makeelement("Unit", {"name": name})
            base = self.model_data["base_units"][name]
            unit.append(unit.makeelement("BaseUnit", {k: str(v) for k, v in base.items()}))
            units.append(unit)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        # As ilc_fmi/fmu/controller/variables.py says: at a communication point no output depends on an input
        # set there; the outputs are computed in initialization mode (when read, and at its end) from everything
        # known then.
        structure = root.find("ModelStructure")
        initial = structure.makeelement("InitialUnknowns", {})
        for unknown in structure.find("Outputs"):
            unknown.set("dependencies", "")
            initial.append(initial.makeelement("Unknown", {"index": unknown.get("index")}))
        structure.append(initial)
        return root

    @_reports_errors
    def enter_initialization_mode(self):
        self._initialising = True

    @_reports_errors
    def exit_initialization_mode(self):
        self._trial = self._prepared_trial()
        self._initialising, self._prepared = False, None
        self._time = 0.0
        self._compute(0)

    def _prepared_trial(self):
        """The trial of the parameters as they are now, with its gains, reference, memory and law; made again
        only after a parameter was set."""
        if self._prepared is None:
            self._prepared = self._prepare_trial()
        return self._prepared

    def _prepare_trial(self):
        gains = law.Gains(
            Kp=self.Kp, Kd=self.Kd, gamma=self.gamma, gamma_weight=self.gamma_weight,
            tau_max=self.tau_max if self.tau_saturation else None, q_filter_cutoff=self.q_filter_cutoff,
            learning_shift=self.learning_shift, tau_ilc_max=self.tau_max,
        )
        if self.trial < 0:
            raise ValueError(f"trial = {self.trial} must be >= 0")
        ref, tau_id = self._reference_and_inverse_dynamics()
        if self.trial == 0:
            self._tau_ilc_in = None
        elif not self.memory_in:
            raise ValueError(f"trial {self.trial} needs a learning memory: memory_in is empty")
        else:
            self._tau_ilc_in = _read_memory_of_any_grid(self.memory_in, self.n_joints)
        self._gains, self._step = gains, None  # the first do_step fixes the step
        self._reference = ref, tau_id
        # Sample 0 (t = 0) is the same on every grid: computed now on the reference's own grid, which
        # the trial keeps if the host steps with the reference's sample period.
        tau_ilc = np.zeros((len(ref), self.n_joints))
        if self._tau_ilc_in is not None:
            tau_ilc = self._tau_ilc_in if len(self._tau_ilc_in) == len(ref) else _first_row(self._tau_ilc_in, len(ref))
        trial = law.Trial(ref.q_d, ref.qd_d, tau_id, tau_ilc, gains, ref.dt)
        if self.law == norm_optimal.NAME:
            norm_optimal.check_weights(self.Kp, self.norm_optimal_qe, self.norm_optimal_r)
        shipped = (user_law.SHIPPED, norm_optimal.NAME)
        self._user_law = None if self.law in shipped else user_law.load_law(self.law, gains, ref.dt)
        return trial

    @_reports_errors
    def do_step(self, current_time, step_size):
        try:
            if self._step is None:
                self._fix_grid(current_time, step_size)
            n = self._grid_index(current_time, step_size)
        except _Refused as refusal:
            # pythonfmu turns an exception into fmi2Fatal; a refused step leaves the instance intact, so
            # it returns False instead: fmi2Discard, no time advanced, and the reason logged as an error.
            self.log(str(refusal), Fmi2Status.error)
            return False
        self._compute(n)
        self._time = current_time + step_size
        return True

    def _fix_grid(self, current_time, step_size):
        """The first step sets the trial's grid t_n = n h; on another h than the reference's, the reference
        is resampled onto it and tau_id computed there (before sample 1 needs it)."""
        ref, tau_id = self._reference
        if not (np.isfinite(step_size) and step_size > 0.0):
            raise _Refused(f"communication step {step_size!r} s must be positive")
        if abs(current_time) > GRID_TOLERANCE * step_size:
            raise _Refused(f"the first communication point is {current_time!r} s: a trial starts at 0 s")
        duration = float(ref.time[-1])
        if abs(step_size - ref.dt) <= STEP_TOLERANCE * ref.dt:
            h, q_d, qd_d = ref.dt, ref.q_d, ref.qd_d  # the reference's own grid: the trial made at initialisation
        elif step_size > duration:
            raise _Refused(f"communication step {step_size!r} s is longer than the reference ({duration!r} s)")
        else:
            h = step_size
            q_d, qd_d, tau_id = self._resampled(ref, h)
        memory_in = self._tau_ilc_in
        if memory_in is not None and len(memory_in) != len(q_d):
            grid = f", a grid of about {duration / (len(memory_in) - 1):.6g} s," if len(memory_in) > 1 else ""
            raise _Refused(
                f"{self.memory_in}: learning memory has {len(memory_in)} samples{grid} over the reference's "
                f"{duration!r} s; this trial's grid "
                f"is the host's step {h!r} s with {len(q_d)} samples: a memory from another step size cannot be "
                "used (start from trial 0 with this step)"
            )
        if h != ref.dt:
            tau_ilc = np.zeros((len(q_d), self.n_joints)) if memory_in is None else memory_in
            try:
                self._trial = law.Trial(q_d, qd_d, tau_id, tau_ilc, self._gains, h)
            except ValueError as err:
                raise _Refused(f"with the communication step {h!r} s: {err}") from None
        self._step = h

    def _grid_index(self, current_time, step_size):
        """The sample n of the communication point current_time = n h; refused off the fixed step or grid."""
        dt = self._trial.dt
        if abs(step_size - dt) > STEP_TOLERANCE * dt:
            raise _Refused(
                f"communication step {step_size!r} s differs from this trial's fixed step {dt!r} s, set by its first "
                "step: the controller needs one fixed communication step per trial"
            )
        n = round(current_time / dt)
        if abs(current_time / dt - n) > GRID_TOLERANCE:
            raise _Refused(f"communication point {current_time!r} s is not on the trial's grid n * {dt!r} s")
        if not 0 <= n < len(self._trial):
            end = (len(self._trial) - 1) * dt
            raise _Refused(f"communication point {current_time!r} s is outside the reference [0, {end!r}] s")
        return n

    @_reports_errors
    def terminate(self):
        if self._trial is None:
            return
        n = round(self._time / self._trial.dt)
        if n < len(self._trial) and not self._trial.computed[n]:
            self._compute(n)
        if self.memory_out and self._trial.incomplete():
            # A host that stops early (a user ending a run) did nothing wrong: warn, keep the old memory.
            self.log(f"{self.memory_out}: not written, {self._trial.incomplete()}", Fmi2Status.warning)
        elif self.memory_out:
            try:
                tau_ilc = self._next_tau_ilc()
            except ValueError as err:
                raise ValueError(f"{self.memory_out}: not written, {err}") from None
            memory.write_memory(self.memory_out, tau_ilc)

    def _next_tau_ilc(self):
        """The next trial's tau_ilc by the law `law` names."""
        if self.law == norm_optimal.NAME:
            return self._norm_optimal_tau_ilc()
        if self._user_law is None:
            return self._trial.next_tau_ilc()
        return user_law.next_tau_ilc(self.law, self._user_law, self._trial)

    def _norm_optimal_tau_ilc(self):
        """The norm-optimal update over the nominal model linearised along the trial's grid (the model reused
        while the reference, the nominal model and the step stay)."""
        trial = self._trial
        key = None if self._initialisation is None else (
            self._initialisation, trial.dt, len(trial), self.norm_optimal_armature.tobytes(),
            bool(self.norm_optimal_settled_start))
        Ad, Bd, stiffness = _MODELS.get(key, self._linearised_arm)
        loop = norm_optimal.loop_of(Ad, Bd, self._gains, bool(self.norm_optimal_velocity_from_position), trial.dt,
                                    stiffness)
        return norm_optimal.next_norm_optimal_tau_ilc(trial, loop, self.norm_optimal_qe, self.norm_optimal_r)

    def _linearised_arm(self):
        """(Ad, Bd, the settled start's stiffness or None) of the nominal model along the trial's grid."""
        trial, (ref, _) = self._trial, self._reference
        qdd_d = ref.qdd_d
        if len(trial) != len(ref):
            qdd_d = resample.hermite5(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d, resample.grid(float(ref.time[-1]),
                                                                                             trial.dt))[2]
        jacobians = self._casadi_function("rnea_jacobians.casadi", "the nominal model's Jacobians")
        dtau_dq, dtau_dqd, M = linear_model.jacobians_along(jacobians, trial.q_d, trial.qd_d, qdd_d, self.p_nominal)
        A, B = linear_model.state_space(dtau_dq, dtau_dqd, M + np.diag(self.norm_optimal_armature))
        Ad, Bd = linear_model.zero_order_hold(A, B, trial.dt)
        stiffness = None
        if self.norm_optimal_settled_start:  # d rnea / d q at rest on q_d(0)
            rest = np.zeros((1, trial.q_d.shape[1]))
            stiffness = linear_model.jacobians_along(jacobians, trial.q_d[:1], rest, rest, self.p_nominal)[0][0]
        return Ad, Bd, stiffness

    def _resampled(self, ref, h):
        """q_d, qd_d (resampled onto n h) and tau_id there, reused while the reference, model and h stay."""
        def make():
            time = resample.grid(float(ref.time[-1]), h)
            q_d, qd_d, qdd_d = resample.hermite5(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d, time)
            tau_id = self._inverse_dynamics(reference_file.Reference(time, q_d, qd_d, qdd_d))
            for array in (q_d, qd_d, tau_id):
                array.flags.writeable = False  # shared by later trials
            return q_d, qd_d, tau_id

        return _GRIDS.get(None if self._initialisation is None else (self._initialisation, h), make)

    def _reference_and_inverse_dynamics(self):
        """The reference and its tau_id, reused from a recent initialisation in this process when the
        reference file, the nominal rnea and the nominal parameters are the same (trial after trial)."""
        path = Path(self.reference or Path(self.resources) / "reference.csv")
        try:
            key = (read_regular_file(path, reference_file.MAX_BYTES),
                   (Path(self.resources) / "rnea.casadi").read_bytes(), self.p_nominal.tobytes())
        except OSError:
            key = None  # the reader below reports it

        def make():
            ref = reference_file.read_reference(path, self.n_joints)
            tau_id = self._inverse_dynamics(ref)
            for array in (ref.time, ref.q_d, ref.qd_d, ref.qdd_d, tau_id):
                array.flags.writeable = False  # shared by later trials
            return ref, tau_id

        found = _INITIALISATIONS.get(key, make)
        self._initialisation = key  # what the grid and the law's model of this trial are kept by
        return found

    def _inverse_dynamics(self, ref):
        """tau_id (N, joints) over the whole reference, one vectorised call of the nominal rnea."""
        bad = ~np.isfinite(self.p_nominal)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"{self._nominal_names[i]} = {self.p_nominal[i]} must be finite")
        rnea = self._casadi_function("rnea.casadi", "the nominal inverse dynamics")
        tau_id = rnea.map(len(ref))(ref.q_d.T, ref.qd_d.T, ref.qdd_d.T, self.p_nominal)
        return np.array(tau_id).T

    def _casadi_function(self, name, what):
        """A serialized CasADi Function of the resources."""
        path = Path(self.resources) / name
        try:
            return ca.Function.deserialize(path.read_text())
        except RuntimeError as err:
            first = str(err).strip().splitlines()[-1]
            raise RuntimeError(
                f"{path}: cannot load {what} (written by casadi "
                f"{self.model_data['casadi_version']}, this is casadi {ca.__version__}): {first}"
            ) from None

    def _compute(self, n, trial=None):
        s = (self._trial if trial is None else trial).sample(n, self.q, self.qd)
        self.e[:], self.tau_fb[:], self.tau[:] = s.e, s.tau_fb, s.tau
        self.tau_id[:], self.tau_ilc[:] = s.tau_id, s.tau_ilc
