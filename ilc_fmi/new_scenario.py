"""`ilc-fmi scenario new`: a scenario source for any arm, each number from a rule its comments state.

The task is `ellipse_task.place_ellipse`'s, the gains `gains.pd_gains`'; the loop has `ellipse`'s delay
(COMMUNICATION_DELAY steps beyond the computation's one), no noise and nothing that differs from trial to
trial, so that the scenario shows learning alone. The model error to learn: the controller's model is the
arm's default inertial set with every link's mass and inertia scaled by NOMINAL_SCALE (centres of mass
kept), with the drive's armature and viscous damping; the Coulomb friction it does not know.
"""

import textwrap

import numpy as np

from .analysis.siso import joint_table
from .files.toml_file import toml_key, toml_string
from .task.arm_view import INERTIA_NAMES
from .task.ellipse_task import MARGIN_DEG, SHRINK, TORQUE_SHARE, VELOCITY_SHARE, place_ellipse, task_dimension
from .task.gains import COMMUNICATION_DELAY, PHASE_MARGIN_DEG, ZETA, lap_gains

NOMINAL_SCALE = 0.85
GAMMA = 1.0
GAMMA_HALVINGS = 3
Q_FILTER_CUTOFF = 10.0  # Hz, today's law
TRIALS = 4
SEED = 1
COMMENT_WIDTH = 110
GAIN_DIGITS = 5  # significant


def _number(value, digits=10):
    text = format(float(value), f".{digits}g")
    return text if any(c in text for c in ".en") else text + ".0"


def _vector(values, digits=10):
    return "[" + ", ".join(_number(v, digits) for v in values) + "]"


def _worst(values, text):
    j = int(np.argmax(values))
    return f"{text} {values[j]:.0%} (joint {j + 1})"


def _learning_gain(D, damping, Kp, Kd, shift, dt):
    """(gamma, the largest |Q (1 - gamma z^shift T)| of a joint alone): GAMMA, halved (at most GAMMA_HALVINGS
    times) until that is below 1, the monotonic-convergence condition."""
    gamma = GAMMA
    for _ in range(GAMMA_HALVINGS + 1):
        table = joint_table(D, damping, Kp, Kd, np.full(len(D), gamma), shift, Q_FILTER_CUTOFF, dt,
                            extra_delay=COMMUNICATION_DELAY)
        worst = max(g for g, _ in table)
        if worst < 1.0:
            break
        gamma /= 2.0
    return gamma, worst


def _comment(text):
    return ["# " + line for line in textwrap.wrap(" ".join(text.split()), COMMENT_WIDTH)]


def scenario_text(arm, name, placement=None, arm_entry=None):
    """The scenario source (TOML) of the arm's ellipse task, its rules and their numbers in its comments;
    `arm_entry` is what its `arm =` says (default: the arm's name)."""
    placement = placement or place_ellipse(arm)
    task, reference = placement.task, placement.reference
    dt = reference.dt
    delay = 1 + COMMUNICATION_DELAY
    Kp, Kd, omega_j, D, coupling = lap_gains(arm, reference, delay)
    shift = 1 + delay  # the loop's delay and the sampled plant's own step, as `ellipse`'s 4
    gamma, worst_learning = _learning_gain(D, arm.damping, Kp, Kd, shift, dt)
    if task_dimension(arm.n) == 6:
        redundancy = "the 6-D task (the tool point and its orientation at home)" + (
            f", the {arm.n - 6} redundant joint(s) moved in the null space towards home" if arm.n > 6 else "")
    else:
        redundancy = ("the tool point only, its orientation free, by damped least squares, any joint the tool "
                      "point leaves free moved in the null space towards home")
    closest = int(np.argmin(placement.limit_distance_deg))
    scaled = {"mass": arm.mass * NOMINAL_SCALE,
              **{key: arm.inertia[:, k] * NOMINAL_SCALE for k, key in enumerate(INERTIA_NAMES)}}
    coulomb = bool(np.any(arm.coulomb != 0.0))
    lines = [
        *_comment(f"Written by `ilc-fmi scenario new --arm {arm.name}`: the paper's kind of task for this arm, "
                  "each number from a rule stated beside it (the rules: ilc_fmi/task). Trial 0 runs the "
                  "controller's model with PD feedback; each later trial learns (eq. 6) from the one before."),
        f"name = {toml_string(name)}",
        "description = " + toml_string(f"The ellipse task placed for the {arm.name}: learning a 15 % model error "
                                       "through a delayed PD loop."),
        f"arm = {toml_string(arm_entry or arm.name)}",
        "",
        "[reference]",
        *_comment(f"A lap of the tool point in 9.8 s (9665 samples) with the paper's timing law "
                  f"(ilc_fmi.task.reference), from {placement.start}, in the horizontal plane through the tool "
                  f"point there; semi_axis_x is radial (along the horizontal from the base's z axis to the tool "
                  f"point), semi_axis_y lateral. Placed by shrinking the paper's 105 x 55 mm by {SHRINK:g} until "
                  f"every joint stays {MARGIN_DEG:g} deg inside its limits, within {VELOCITY_SHARE:.0%} of qd_max "
                  f"and {TORQUE_SHARE:.0%} of tau_max (the real arm's inverse dynamics): "
                  f"{placement.sizes_tried} size(s) tried. Along this lap the closest approach to a limit is "
                  f"{placement.limit_distance_deg[closest]:.1f} deg (joint {closest + 1}), "
                  + _worst(placement.velocity_share, "the peak velocity") + " of qd_max, "
                  + _worst(placement.torque_share, "the peak torque") + " of tau_max."),
        *_comment(f"Inverse kinematics ({arm.n} joints): {redundancy}."),
        f"start_posture_deg = {_vector(task.start_posture_deg)}",
        f"semi_axis_x = {_number(task.semi_axis_x)}   # m",
        f"semi_axis_y = {_number(task.semi_axis_y)}   # m",
        f"direction = {task.direction}   # -1: the lap first moves inwards",
        "",
        "[trials]",
        f"count = {TRIALS}",
        f"seed = {SEED}",
        "",
        "[plant]",
        *_comment(f'The real arm: its default inertial set ("{arm.inertial_set}") with the drive data of its '
                  "description."),
        f"inertial_set = {toml_string(arm.inertial_set)}",
        f"armature = {_vector(arm.armature)}   # kg.m2",
        f"damping = {_vector(arm.damping)}   # N.m.s/rad",
        *([f"coulomb = {_vector(arm.coulomb)}   # N.m, unknown to the controller"] if coulomb else []),
        *_comment(f"The loop: one step of computation delay and {COMMUNICATION_DELAY} of communication, as "
                  "`ellipse`'s; no noise and nothing that differs from trial to trial."),
        f"input_delay = {COMMUNICATION_DELAY}",
        "",
        "[controller]",
        *_comment(f"The model error to learn: the arm's own set with every link's mass and inertia "
                  f"x{NOMINAL_SCALE:g} (centres of mass kept), so gravity and inertia torques fall 15 % short; "
                  "the armature and damping it knows" + (", the Coulomb friction not." if coulomb else ".")),
        f"nominal_set = {toml_string(arm.inertial_set)}",
        *[f"{toml_key('nominal.' + key)} = {_vector(values)}" for key, values in scaled.items()],
        f"{toml_key('nominal.armature')} = {_vector(arm.armature)}",
        f"{toml_key('nominal.damping')} = {_vector(arm.damping)}",
        *_comment(f"PD (ilc_fmi/task/gains.py): per joint a double integrator of inertia D = diag M(home) of the "
                  f"real arm, armature included, = {_vector(D, 4)} kg.m2, with both poles at -omega_j: Kp = D "
                  f"omega_j^2, Kd = 2 zeta D omega_j, zeta {ZETA:g}. omega = {omega_j / np.sqrt(coupling):.2f} "
                  f"rad/s leaves a {PHASE_MARGIN_DEG:g} deg phase margin after the loop's {delay} steps of delay "
                  f"and the hold's half step at dt = {1e3 * dt:.4f} ms; omega_j = sqrt(s) omega = {omega_j:.2f} "
                  f"rad/s with s = {coupling:.3f}, the smallest eigenvalue of D^-1/2 M(q) D^-1/2 along the lap, so "
                  "that no mode of the coupled joints has its poles beyond -omega."),
        f"Kp = {_vector(Kp, GAIN_DIGITS)}   # N.m/rad",
        f"Kd = {_vector(Kd, GAIN_DIGITS)}   # N.m.s/rad",
        *_comment(f"The update learns tau_ilc[n] from tau_fb[n + {shift}]: the {delay} steps of delay and the "
                  f"sampled plant's own one. gamma: {GAMMA:g}, halved until the largest |Q (1 - gamma z^{shift} T)| "
                  f"of a joint alone (ilc_fmi.analysis.siso, with today's {Q_FILTER_CUTOFF:g} Hz zero-phase "
                  f"Q-filter) is below 1, so that each trial shrinks the repetitive error: {worst_learning:.3f} at "
                  f"gamma {gamma:g}" + ("." if worst_learning < 1.0 else ", still not below 1: learning may grow "
                                          "the error at some frequency.")),
        f"gamma = {_number(gamma)}",
        f"learning_shift = {shift}",
        f"q_filter_cutoff = {_number(Q_FILTER_CUTOFF)}   # Hz",
    ]
    return "\n".join(lines) + "\n"
