"""The paper's arm as most tests use it: its Arm, its parameter layout, and the model functions bound to it."""

from ilc_fmi.arm import dynamics as _dynamics
from ilc_fmi.arm import kinematics as _kinematics
from ilc_fmi.arm import load_arm
from ilc_fmi.arm import parameters as _parameters

IIWA = load_arm("iiwa14")
LAYOUT = _parameters.layout(IIWA)
PARAMETERS = LAYOUT.parameters
N_PARAMETERS = LAYOUT.size
INDEX = LAYOUT.index
GRAVITY = LAYOUT.gravity


def parameter_vector(*args, **kwargs):
    return _parameters.parameter_vector(IIWA, *args, **kwargs)


def file_parameter_vector(**terms):
    """The iiwa file's own parameters: the plant FMU's start values."""
    return _parameters.file_parameter_vector(IIWA, **terms)


def dynamics_functions():
    return _dynamics.dynamics_functions(IIWA)


def kinematics_functions():
    return _kinematics.kinematics_functions(IIWA)


def flange_pose(q):
    return _kinematics.flange_pose(IIWA, q)
