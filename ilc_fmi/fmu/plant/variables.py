"""The plant FMU's variables, per arm: the one table from which modelDescription.xml, the C variable table
and the documentation are all generated.

For an arm of up to 9 joints (the iiwa's 7) value references come in blocks of ten so that joint i of a
vector sits at `block + i` (`q[3]` is 3, `tau[3]` is 43); the physical parameter `p[k]` of
`ilc_fmi.arm.parameters` is `100 + k`. Integers start at 201, the Booleans at 301. The measurement and
disturbance settings added later sit from 400 on (`q_offset[i]` at 400 + i), so that the older value
references stay as they were. With more joints the same table is spread out (`vr_table`).
"""

from dataclasses import dataclass
from functools import cache

import numpy as np

from ...arm.parameters import file_parameter_vector, joint_layout, layout

PLATFORM_SINES = 32  # sinusoids per axis of the platform acceleration

# First value reference of each block for an arm of up to 9 joints; joint i (1-based) of a vector block
# is at block + i.
VR = {
    "q": 0,
    "qd": 10,
    "der(q)": 20,
    "der(qd)": 30,
    "tau": 40,
    "a_base": 50,
    "g_eff": 53,
    "q0": 60,
    "qd0": 70,
    "tau_max": 80,
    "platform_accel_rms": 91,
    "platform_accel_rms_z": 92,
    "platform_f_min": 93,
    "platform_f_max": 94,
    "platform_tilt_max": 95,
    "p": 100,
    "n_substeps": 201,
    "seed": 202,
    "trial": 203,
    "input_delay": 204,
    "input_jitter": 205,
    "tau_saturation": 301,
    "velocity_from_position": 302,
    "q_offset": 400,
    "encoder_resolution": 410,
    "platform_rock_rms": 411,
    "platform_rock_f_min": 412,
    "platform_rock_f_max": 413,
    "platform_pivot_height": 414,
    "friction_variation": 415,
}
MAX_INPUT_DELAY = 30
VR_BLOCKS_BEFORE_P = list(VR).index("p")

@cache
def vr_table(n: int) -> dict:
    """The first value reference of each block for an arm of n joints: VR itself up to 9 joints; beyond,
    vector blocks 10 * ceil((n + 1) / 10) apart, the parameters after them and each later group on the next
    hundred, in VR's order."""
    if n <= 9:
        return VR
    stride = 10 * -(-(n + 1) // 10)
    table = {name: VR[name] // 10 * stride + VR[name] % 10 for name in list(VR)[:VR_BLOCKS_BEFORE_P]}
    table["p"] = 10 * stride
    after_p = -(-(10 * stride + joint_layout(n).size) // 100) * 100
    integers = ("n_substeps", "seed", "trial", "input_delay", "input_jitter")
    table.update({name: after_p + 1 + k for k, name in enumerate(integers)})
    table.update({"tau_saturation": after_p + 101, "velocity_from_position": after_p + 102})
    table["q_offset"] = after_p + 200
    later = ("encoder_resolution", "platform_rock_rms", "platform_rock_f_min", "platform_rock_f_max",
             "platform_pivot_height", "friction_variation")
    table.update({name: after_p + 200 + stride + k for k, name in enumerate(later)})
    return table
  # communication steps, each of input_delay and input_jitter

DEFAULT_N_SUBSTEPS = 4
STOP_TIME = 1.0  # a naive default run (zero torque: the arm falls) stays finite, see the documentation
STEP_SIZE = 9.8 / 9664


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean
    causality: str
    variability: str
    description: str
    initial: str | None = None
    start: float | int | bool | None = None
    unit: str | None = None
    declared_type: str | None = None
    min: float | int | None = None
    max: float | int | None = None
    derivative_of: str | None = None  # name of the state this variable is the derivative of


# name -> (quantity, unit, display unit)
TYPES = {
    "Angle": ("Angle", "rad", "deg"),
    "AngularVelocity": ("AngularVelocity", "rad/s", "deg/s"),
    "AngularAcceleration": ("AngularAcceleration", "rad/s2", "deg/s2"),
    "Torque": ("Torque", "N.m", None),
    "Acceleration": ("Acceleration", "m/s2", None),
}

# unit -> (SI base unit exponents, display units as name -> factor)
UNITS = {
    "rad": ({"rad": 1}, {"deg": 180 / np.pi}),
    "rad/s": ({"rad": 1, "s": -1}, {"deg/s": 180 / np.pi}),
    "rad/s2": ({"rad": 1, "s": -2}, {"deg/s2": 180 / np.pi}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "kg": ({"kg": 1}, {}),
    "m": ({"m": 1}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "m/s2": ({"m": 1, "s": -2}, {}),
    "Hz": ({"s": -1}, {}),
    "s": ({"s": 1}, {}),
}

# Bounds of the physical parameters; the others are unbounded.
_PARAMETER_MIN = {"mass": 0.0, "I_xx": 0.0, "I_yy": 0.0, "I_zz": 0.0, "armature": 0.0, "damping": 0.0,
                  "coulomb": 0.0, "coulomb_velocity": 1e-6, "payload_mass": 0.0}


def _element(stem, i):
    """`q[3]`, and `der(q[3])` for the stem `der(q)`."""
    return f"der({stem[4:-1]}[{i}])" if stem.startswith("der(") else f"{stem}[{i}]"


def _joints(n, stem, block, **fields):
    description = fields.pop("description")
    return [
        Variable(name=_element(stem, i), vr=vr_table(n)[block] + i, description=f"{description}, joint {i}", **{
            key: (value[i - 1] if isinstance(value, (list, tuple, np.ndarray)) else value)
            for key, value in fields.items()
        })
        for i in range(1, n + 1)
    ]


def _physical_parameters(arm):
    nominal = file_parameter_vector(arm)
    result = []
    for k, parameter in enumerate(layout(arm).parameters):
        stem = parameter.name.split("[")[0]
        result.append(Variable(
            name=parameter.name, vr=vr_table(arm.n)["p"] + k, type="Real", causality="parameter", variability="fixed",
            initial="exact", start=float(nominal[k]), unit=parameter.unit, description=parameter.description,
            min=_PARAMETER_MIN.get(stem),
        ))
    return result


def model_identifier(arm, fmi_version="2.0") -> str:
    """The plant FMU's model identifier, which names its binaries: the arm's name (iiwa14.fmu), and for the FMI 3.0
    edition the name of its file (iiwa14_fmi3.fmu), so that both editions' sources, each prefixed with its own
    identifier as importers do, link into one program."""
    return arm.name if fmi_version == "2.0" else f"{arm.name}_fmi3"


def home_posture(arm) -> str:
    """How the default q0 is named: the paper's arm keeps the paper's words."""
    if arm.home_source:
        return arm.home_source
    return "the paper's home posture" if arm.name == "iiwa14" else f"the home posture of {arm.name}"


def n_states(arm) -> int:
    return 2 * arm.n


@cache
def model_variables(arm) -> tuple[Variable, ...]:
    """All variables of the arm's plant, ordered by value reference within each type."""
    n, VR = arm.n, vr_table(arm.n)  # noqa: N806 (the table's name above)
    joints = range(1, n + 1)
    real = dict(type="Real")
    state = dict(real, causality="output", variability="continuous", initial="calculated")
    parameter = dict(real, causality="parameter", variability="fixed", initial="exact")
    local = dict(real, causality="local", variability="continuous", initial="calculated")
    platform = [
        ("platform_accel_rms", 0.0, "m/s2", 0.0, None,
         "RMS of each horizontal (x, y) component of the platform acceleration a_base"),
        ("platform_accel_rms_z", 0.0, "m/s2", 0.0, None, "RMS of the vertical component of a_base"),
        ("platform_f_min", 0.5, "Hz", 0.0, None, "Lowest frequency of the platform acceleration"),
        ("platform_f_max", 5.0, "Hz", 0.0, None, "Highest frequency of the platform acceleration"),
        ("platform_tilt_max", 0.0, "rad", 0.0, 0.5, "Largest static tilt of the platform (drawn per trial)"),
    ]
    measurement = [  # (name, start, unit, min, max, description), set from 410 on
        ("encoder_resolution", 0.0, "rad", 0.0, 0.1,
         "Quantisation step of the reported joint angles q in Co-Simulation (0 = exact)"),
        ("platform_rock_rms", 0.0, "rad", 0.0, 0.1,
         "RMS of the platform's rocking angle about each horizontal axis (drawn per trial)"),
        ("platform_rock_f_min", 2.0, "Hz", 0.0, None, "Lowest frequency of the rocking"),
        ("platform_rock_f_max", 6.0, "Hz", 0.0, None, "Highest frequency of the rocking"),
        ("platform_pivot_height", 0.0, "m", 0.0, None,
         "Height of the robot's base above the axis the platform rocks about"),
        ("friction_variation", 0.0, None, 0.0, 0.5,
         "Relative standard deviation of each joint's friction from trial to trial (0 = none)"),
    ]
    axes = "xyz"
    variables = (
        _joints(n, "q", "q", **state, declared_type="Angle", description="Joint angle")
        + _joints(n, "qd", "qd", **state, declared_type="AngularVelocity", description="Joint velocity")
        + _joints(n, "der(q)", "der(q)", **local, declared_type="AngularVelocity",
                  derivative_of=[f"q[{i}]" for i in joints], description="Derivative of q")
        + _joints(n, "der(qd)", "der(qd)", **local, declared_type="AngularAcceleration",
                  derivative_of=[f"qd[{i}]" for i in joints], description="Joint acceleration")
        + _joints(n, "tau", "tau", type="Real", causality="input", variability="continuous", start=0.0,
                  declared_type="Torque", description="Joint torque command")
        + [Variable(f"a_base[{j + 1}]", VR["a_base"] + j + 1, description=f"Platform acceleration, base {axes[j]}",
                    unit="m/s2", **local) for j in range(3)]
        + [Variable(f"g_eff[{j + 1}]", VR["g_eff"] + j + 1, description=f"Effective gravity, base {axes[j]}",
                    unit="m/s2", **local) for j in range(3)]
        + _joints(n, "q0", "q0", **parameter, start=arm.home, declared_type="Angle",
                  description=f"Initial joint angle (default: {home_posture(arm)})")
        + _joints(n, "qd0", "qd0", **parameter, start=0.0, declared_type="AngularVelocity",
                  description="Initial joint velocity")
        + _joints(n, "tau_max", "tau_max", **parameter, start=arm.tau_max, declared_type="Torque", min=0.0,
                  description="Torque limit (datasheet), applied when tau_saturation is true")
        + [Variable(name, VR[name], unit=unit, start=start, min=lo, max=hi, description=text, **parameter)
           for name, start, unit, lo, hi, text in platform]
        + _physical_parameters(arm)
        + _joints(n, "q_offset", "q_offset", **parameter, start=0.0, declared_type="Angle",
                  description="Joint-zero offset: the arm moves as if at q + q_offset while the joint reports q")
        + [Variable(name, VR[name], unit=unit, start=start, min=lo, max=hi, description=text, **parameter)
           for name, start, unit, lo, hi, text in measurement]
        + [
            Variable("n_substeps", VR["n_substeps"], "Integer", "parameter", "fixed",
                     "RK4 steps per co-simulation communication step", initial="exact",
                     start=DEFAULT_N_SUBSTEPS, min=1, max=100000),
            Variable("seed", VR["seed"], "Integer", "parameter", "fixed",
                     "Seed of the platform disturbance (with trial)", initial="exact", start=0, min=0),
            Variable("trial", VR["trial"], "Integer", "parameter", "fixed",
                     "Trial index: each trial draws a new platform motion", initial="exact", start=0, min=0),
            Variable("input_delay", VR["input_delay"], "Integer", "parameter", "fixed",
                     "Communication delay of tau: whole communication steps (Co-Simulation)", initial="exact",
                     start=0, min=0, max=MAX_INPUT_DELAY),
            Variable("input_jitter", VR["input_jitter"], "Integer", "parameter", "fixed",
                     "Jitter of tau: up to this many further steps late, drawn per step (Co-Simulation)",
                     initial="exact", start=0, min=0, max=MAX_INPUT_DELAY),
            Variable("tau_saturation", VR["tau_saturation"], "Boolean", "parameter", "fixed",
                     "Clamp the applied torque to +-tau_max", initial="exact", start=False),
            Variable("velocity_from_position", VR["velocity_from_position"], "Boolean", "parameter", "fixed",
                     "Report qd as the backward difference of the reported q over the step (Co-Simulation)",
                     initial="exact", start=False),
        ]
    )
    return tuple(variables)


@dataclass(frozen=True)
class ArrayVariable:
    """An FMI 3.0 variable: `count` consecutive scalars of the table from `first` on (count 1: a scalar)."""
    name: str
    first: Variable
    count: int


def _stem(name):
    """`q` for `q[3]`, `der(q)` for `der(q[3])`; None for a scalar name."""
    if name.startswith("der(") and name.endswith("])"):
        return f"der({name[4:].split('[')[0]})"
    return name.split("[")[0] if name.endswith("]") else None


@cache
def array_variables(arm) -> tuple[ArrayVariable, ...]:
    """The variables grouped the FMI 3.0 way: each vector `x[1]`..`x[n]` (consecutive value references)
    becomes one array `x` with the value reference of `x[1]`; the others stay scalars."""
    groups: list[list[Variable]] = []
    for v in model_variables(arm):
        stem = _stem(v.name)
        last = groups[-1] if groups else None
        if stem and last and _stem(last[0].name) == stem and last[-1].vr + 1 == v.vr:
            last.append(v)
        else:
            groups.append([v])
    return tuple(ArrayVariable(_stem(g[0].name) or g[0].name, g[0], len(g)) for g in groups)

