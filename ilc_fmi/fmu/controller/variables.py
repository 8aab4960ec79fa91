"""The variables of both controller FMUs: the one table from which `ilc_controller_native.fmu`'s
modelDescription.xml and C variable tables are generated, and which `ilc_controller.fmu` carries in its
resources/model.json for its slave (`slave.py`) to register, in the same order.

Names, types, value references, causalities, start values, bounds, units and descriptions are thus the
same in both, so that a host can swap one FMU for the other; a test compares the two model descriptions.
"""

from functools import cache

from ...arm.parameters import layout, parameter_vector
from ...laws import law, norm_optimal
from ..plant.variables import Variable

# The inputs and outputs, in the order of their value references (n each from 0 on, for an arm of n joints).
SIGNALS = (
    ("q", "rad", "input", "Measured joint position"),
    ("qd", "rad/s", "input", "Measured joint velocity"),
    ("tau", "N.m", "output", "Joint torque command tau = tau_ilc + tau_id + tau_fb"),
    ("tau_id", "N.m", "output", "Nominal inverse dynamics torque tau_id"),
    ("tau_fb", "N.m", "output", "PD feedback torque tau_fb = Kp e + Kd de"),
    ("tau_ilc", "N.m", "output", "Learned feedforward torque tau_ilc"),
    ("e", "rad", "output", "Tracking error e = q_d - q"),
)

# Units the model description declares, as SI base-unit exponents (FMI 2.0 BaseUnit).
BASE_UNITS = {
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "m/s2": {"m": 1, "s": -2},
    "rad/s2": {"rad": 1, "s": -2},
    "Hz": {"s": -1},
    "1": {},
}

_PATH = " (absolute, or relative to the host's working directory)"


# At a communication point no output depends on an input set there: every output is computed from the
# inputs given before the end of initialization or before fmi2DoStep, in that call. Both FMUs declare it
# (ModelStructure: Outputs with no dependencies; the outputs are InitialUnknowns, computed when read in
# initialization mode and when it ends).
def _vector(n, stem, vr, unit, text, causality="parameter", start=0.0, minimum=None, suffix=""):
    fields = {
        "input": dict(variability="continuous"),
        "output": dict(variability="continuous", initial="calculated"),
        "parameter": dict(variability="fixed"),
    }[causality]
    starts = start if isinstance(start, (list, tuple)) else [start] * n
    return [
        Variable(name=f"{stem}[{i + 1}]", vr=vr + i, type="Real", causality=causality,
                 description=f"{text} of joint {i + 1}{suffix}", unit=unit, min=minimum,
                 start=None if causality == "output" else float(starts[i]), **fields)
        for i in range(n)
    ]


def nominal_set(arm) -> str:
    """The inertial set the nominal parameters start at: the arm's default (the iiwa's: drake)."""
    return arm.default_set


def default_gains(arm, reference):
    """(Kp, Kd) start values: the paper's gains for the iiwa (law.DEFAULT_KP, DEFAULT_KD); for another arm
    those `ilc-fmi scenario new` gives it on the FMU's reference (`task.gains.lap_gains`: critically damped
    joints whose bandwidth leaves a 60 deg phase margin at the reference's step with `ellipse`'s delay)."""
    if arm.name == "iiwa14":
        return tuple(law.DEFAULT_KP), tuple(law.DEFAULT_KD)
    from ...task.arm_view import arm_view
    from ...task.gains import lap_gains

    Kp, Kd = lap_gains(arm_view(arm), reference)[:2]
    return tuple(map(float, Kp)), tuple(map(float, Kd))


def _parameter(name, vr, type_name, description, start, unit=None, minimum=None):
    return Variable(name=name, vr=vr, type=type_name, causality="parameter", variability="fixed",
                    description=description, start=start, unit=unit, min=minimum)


def start_values(arm, reference) -> tuple[tuple[float, ...], ...]:
    """The start values that follow from the FMU's reference: of the inputs q and qd, its first sample q_d(0),
    qd_d(0) (a host that sets no input during initialization then gets the first output for an arm on the
    reference, tau_fb = 0, not for one at q = 0); of Kp and Kd, `default_gains`."""
    return (tuple(map(float, reference.q_d[0])), tuple(map(float, reference.qd_d[0])),
            *default_gains(arm, reference))


@cache
def model_variables(arm, starts=None) -> tuple[Variable, ...]:
    """All variables for `arm`, in the order of their value references (0, 1, 2, ... without gaps: the order
    in which the Python-backed FMU registers them). starts: (q, qd, Kp, Kd) start values, from start_values;
    None where only names and value references matter."""
    n = arm.n
    starts = dict(zip(("q", "qd", "Kp", "Kd"), starts or ()))
    variables = []
    for k, (stem, unit, causality, text) in enumerate(SIGNALS):
        variables += _vector(n, stem, n * k, unit, text, causality, start=list(starts.get(stem, [0.0] * n)))
    vr = n * len(SIGNALS)
    variables += _vector(n, "Kp", vr, "N.m/rad", "Proportional gain", start=list(starts.get("Kp", [0.0] * n)),
                         minimum=0.0)
    variables += _vector(n, "Kd", vr + n, "N.m.s/rad", "Derivative gain", start=list(starts.get("Kd", [0.0] * n)),
                         minimum=0.0)
    variables.append(_parameter("gamma", vr + 2 * n, "Real", "Learning gain gamma (eq. 6), >= 0",
                                law.DEFAULT_GAMMA, "1", 0.0))
    variables += _vector(n, "gamma_weight", vr + 2 * n + 1, "1", "Weight of gamma", start=1.0, minimum=0.0,
                         suffix=" (default 1)")
    vr += 3 * n + 1
    variables.append(_parameter("q_filter_cutoff", vr, "Real",
                                "Cut-off of the zero-phase Q-filter on the update, 0 = off", 0.0, "Hz", 0.0))
    variables.append(_parameter(
        "learning_shift", vr + 1, "Integer", "Delay-aware update: tau_ilc[n] learns from tau_fb[n + "
        "learning_shift] (samples; 2 = the loop's delay, 0 = eq. 6 as printed)", law.DEFAULT_LEARNING_SHIFT))
    variables.append(_parameter("tau_saturation", vr + 2, "Boolean",
                                "Clip tau at +-tau_max and learn only where it did not clip", False))
    variables += _vector(n, "tau_max", vr + 3, "N.m", "Torque limit", start=arm.tau_max.tolist(), minimum=0.0,
                         suffix=" (datasheet); tau_ilc always stays within it")
    vr += 3 + n
    variables += [
        _parameter("reference", vr, "String",
                   "Reference CSV file" + _PATH + "; empty = the reference bundled in the FMU", ""),
        _parameter("memory_in", vr + 1, "String",
                   "Learning memory (.npy, tau_ilc) this trial reads" + _PATH + "; unused in trial 0", ""),
        _parameter("memory_out", vr + 2, "String",
                   "Learning memory (.npy) written when the trial terminates" + _PATH + "; empty = none", ""),
        _parameter("trial", vr + 3, "Integer", "Trial index; 0 = first trial, tau_ilc = 0", 0),
    ]
    vr += 4
    parameters = layout(arm).parameters
    for k, (p, start) in enumerate(zip(parameters, parameter_vector(arm, nominal_set(arm)))):
        description = f"Controller's nominal model: {p.description}"
        variables.append(_parameter(f"nominal.{p.name}", vr + k, "Real", description, float(start), p.unit))
    variables.append(_parameter(
        "law", vr + len(parameters), "String", "The learning update: pd = eq. 6 with the options above; "
        "norm-optimal = the norm-optimal law with the options above and norm_optimal_*; "
        "package.module:Class = a user's law (Python-backed controller only, see its documentation)", "pd"))
    variables += norm_optimal_variables(n, vr + len(parameters) + 1)
    return tuple(variables)


def norm_optimal_variables(n, vr):
    """The norm-optimal law's weights and model options (`norm_optimal`) for n joints, from value reference vr on."""
    return [
        *_vector(n, "norm_optimal_qe", vr, "1", "Norm-optimal law: weight Qe of the tracking error", minimum=0.0,
                 start=norm_optimal.DEFAULT_QE, suffix=f" (default {norm_optimal.DEFAULT_QE:g})"),
        *_vector(n, "norm_optimal_r", vr + n, "1", "Norm-optimal law: weight r (R = r Qe / Kp^2) of "
                 "the change of tau_ilc", minimum=0.0, start=norm_optimal.DEFAULT_R,
                 suffix=f" (default {norm_optimal.DEFAULT_R:g}; > 0)"),
        *_vector(n, "norm_optimal_armature", vr + 2 * n, "kg.m2", "Norm-optimal law's model of the loop: drive "
                 "inertia the nominal model lacks, added to its mass matrix,", minimum=0.0, suffix=" (default 0)"),
        _parameter("norm_optimal_velocity_from_position", vr + 3 * n, "Boolean",
                   "Norm-optimal law's model of the loop: the measured qd is the backward difference of q", False),
        _parameter("norm_optimal_settled_start", vr + 3 * n + 1, "Boolean",
                   "Norm-optimal law's model of the loop: each trial starts at rest where the controller holds "
                   "q_d(0) with tau_ilc[0]", False),
    ]
