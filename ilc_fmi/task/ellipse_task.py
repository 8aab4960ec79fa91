"""The paper's kind of task for any arm: a tool-point ellipse placed inside the arm's limits, and its IK.

Placement (`place_ellipse`): the lap starts at the arm's home posture and runs in the horizontal plane
through the tool point there, its first semi-axis along the horizontal direction from the base's z axis to
the tool point (radial), the second across it (lateral): at the iiwa's q1 = 0 these are the base x and y of
the paper's ellipse. It starts with the paper's semi-axes (105 x 55 mm), timing law and 9.8 s, and shrinks
both semi-axes by SHRINK until the reference keeps every joint MARGIN_DEG inside its position limits, its
peak velocity within VELOCITY_SHARE of qd_max and the inverse-dynamics torque of the real arm (its default
inertial set with its drive data) within TORQUE_SHARE of tau_max, the rest left to feedback and learning;
after TRIES sizes it refuses.

Inverse kinematics (`solve_ik`), the paper's method with the task chosen by the number of joints n: for
n >= 6 the 6-D task (tool point and the orientation it has at home); for n < 6 the tool point only, its
orientation free. Per sample, warm-started from the last: one step in the null space of the task Jacobian
towards the home posture (where the task leaves joints free: n > 6, or n < 6 with more joints than the tool
point's motion needs, as a planar arm's), then damped least-squares Newton steps on the task until it is met
to TASK_TOL, or after max_iter steps to IK_ACCEPT (near a singularity damped least squares creeps: a miss of
1e-10 m is no miss).

Start posture: the arm's home; where no ellipse fits from there, the posture that the home rule of
ilc_fmi.arm.posture gives within the arm's limits (the middle of each joint's limits moved to the largest
manipulability), so that an arm whose home is stretched out or near a limit still gets a task.
"""

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..arm.posture import choose_home
from .reference import Ellipse, lowpass_derivative, tool_path
from .reference_file import Reference

MARGIN_DEG = 10.0  # from each position limit
VELOCITY_SHARE = 0.5  # of qd_max
TORQUE_SHARE = 0.7  # of tau_max
SHRINK = 0.8  # per size tried
TRIES = 12  # sizes tried: down to 0.8^11 = 9 % of the paper's
SEARCH_STRIDE = 8  # the search checks sizes on every 8th sample; the chosen one is checked on all
TASK_TOL = 1e-10  # m (and rad)
IK_ACCEPT = 1e-8  # m (and rad): met, if TASK_TOL is not reached within max_iter steps
DLS_DAMPING = 1e-6
NULL_GAIN = 0.1
RANK_TOL = 1e-10  # singular values of the task Jacobian below this (relative) span its null space


class PlacementError(ValueError):
    """No ellipse fits the arm; the message says why, in one line."""


class IKError(RuntimeError):
    """The inverse kinematics did not meet the task at some sample."""


@dataclass(frozen=True)
class EllipseTask:
    """An ellipse lap as a scenario states it: start posture (deg), semi-axes (m), direction."""

    start_posture_deg: tuple
    semi_axis_x: float  # radial
    semi_axis_y: float  # lateral
    direction: int = -1  # as the paper's: -1 first inwards

    def shape(self):
        return Ellipse(semi_axis_x=self.semi_axis_x, semi_axis_y=self.semi_axis_y, direction=self.direction,
                       start_posture_deg=tuple(self.start_posture_deg))


@dataclass(frozen=True)
class Placement:
    task: EllipseTask
    reference: Reference
    limit_distance_deg: np.ndarray  # (n,) closest approach to a position limit along the lap
    velocity_share: np.ndarray  # (n,) peak |qd_d| / qd_max
    torque_share: np.ndarray  # (n,) peak |tau| / tau_max
    sizes_tried: int
    start: str = "the arm's home posture"  # where the lap starts, and why there


def task_dimension(n):
    return 6 if n >= 6 else 3


def tool_point_path(arm, task, time):
    """Tool positions (N, 3) and the home orientation: the paper's `tool_path` turned to the arm's radial."""
    p0, rotation = (np.array(v) for v in arm.tool_pose(np.radians(task.start_posture_deg)))
    p0 = p0.ravel()
    radial = np.array([p0[0], p0[1], 0.0])
    radial = radial / np.linalg.norm(radial) if np.linalg.norm(radial) > 1e-6 else np.array([1.0, 0.0, 0.0])
    lateral = np.cross([0.0, 0.0, 1.0], radial)
    local = tool_path(task.shape(), np.zeros(3), time)  # in (radial, lateral, up)
    return p0 + np.outer(local[:, 0], radial) + np.outer(local[:, 1], lateral), rotation


def _orientation_error(rotation_target, rotation):
    r = rotation_target @ rotation.T
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


def _task_terms(arm, m):
    """q -> (p_tool, R_tool, the task's m rows of J) as one CasADi call, the IK's inner loop."""
    q = ca.MX.sym("q", arm.n)
    p, rotation = arm.tool_pose(q)
    J = arm.tool_jacobian(q)[:m, :]
    terms = ca.Function("task_terms", [q], [ca.vertcat(ca.vec(p), ca.vec(rotation), ca.vec(J))]).expand()

    def evaluate(q):
        v = terms(q).full().ravel()
        return v[:3], v[3:12].reshape(3, 3, order="F"), v[12:].reshape(m, arm.n, order="F")

    return evaluate


def solve_ik(arm, path, rotation_target, q_start, max_iter=50):
    """Joint trajectory (N, n) that puts the tool point on `path` (and, for n >= 6, keeps `rotation_target`)."""
    m = task_dimension(arm.n)
    terms = _task_terms(arm, m)
    q_home = np.array(q_start, dtype=float)
    q = q_home.copy()
    J = terms(q)[2]
    q_traj = np.empty((len(path), arm.n))
    for k, target in enumerate(path):
        q = q + (np.eye(arm.n) - np.linalg.pinv(J, rcond=RANK_TOL) @ J) @ (NULL_GAIN * (q_home - q))
        for _ in range(max_iter):
            p, rotation, J = terms(q)
            error = np.concatenate([target - p, _orientation_error(rotation_target, rotation)])[:m]
            if np.linalg.norm(error) < TASK_TOL:
                break
            q = q + J.T @ np.linalg.solve(J @ J.T + DLS_DAMPING**2 * np.eye(m), error)
        else:
            if np.linalg.norm(error) >= IK_ACCEPT:
                raise IKError(f"the inverse kinematics misses the ellipse at sample {k} of {len(path)} by "
                              f"{1e3 * np.linalg.norm(error[:3]):.3g} mm" + (
                                  f" and {np.degrees(np.linalg.norm(error[3:])):.3g} deg" if m == 6 else "")
                              + " (out of reach or through a singularity)")
        q_traj[k] = q
    return q_traj


def task_reference(arm, task, stride=1):
    """q_d, qd_d, qdd_d of the lap on every `stride`-th sample of the paper's grid (1: the reference itself)."""
    shape = task.shape()
    time = np.linspace(0.0, shape.duration, shape.samples)[::stride]
    dt = time[1] - time[0]
    path, rotation = tool_point_path(arm, task, time)
    q_d = solve_ik(arm, path, rotation, np.radians(task.start_posture_deg))
    qd_d = lowpass_derivative(q_d, dt, shape.filter_cutoff, shape.filter_order)
    qdd_d = lowpass_derivative(qd_d, dt, shape.filter_cutoff, shape.filter_order)
    return Reference(time, q_d, qd_d, qdd_d)


def limit_figures(arm, reference):
    """(closest approach to a position limit (deg), peak |qd| / qd_max, peak |tau| / tau_max), each (n,)."""
    q = reference.q_d
    distance = np.degrees(np.minimum(q.min(axis=0) - arm.q_min, arm.q_max - q.max(axis=0)))
    velocity = np.abs(reference.qd_d).max(axis=0) / arm.qd_max
    rnea = arm.rnea.map(len(reference))
    tau = np.array(rnea(q.T, reference.qd_d.T, reference.qdd_d.T, arm.p)).T
    return distance, velocity, np.abs(tau).max(axis=0) / arm.tau_max


def limit_problem(arm, reference):
    """Why the reference does not fit the arm's limits with the margins, or None."""
    distance, velocity, torque = limit_figures(arm, reference)
    j = int(np.argmin(distance))
    if distance[j] < MARGIN_DEG:
        return f"joint {j + 1} comes within {distance[j]:.3g} deg of a position limit (margin {MARGIN_DEG:g} deg)"
    j = int(np.argmax(velocity))
    if velocity[j] > VELOCITY_SHARE:
        return f"joint {j + 1} needs {velocity[j]:.0%} of qd_max (at most {VELOCITY_SHARE:.0%})"
    j = int(np.argmax(torque))
    if torque[j] > TORQUE_SHARE:
        return f"joint {j + 1} needs {torque[j]:.0%} of tau_max (at most {TORQUE_SHARE:.0%})"
    return None


def place_ellipse(arm):
    """The largest of the sizes tried that fits the arm (see the module's rule), from home or else from the
    home rule's posture; PlacementError, saying what failed from each and what to try, if none does."""
    problems = []
    starts = [("home", arm.home)]
    ruled = choose_home(lambda q: np.array(arm.tool_jacobian(q)), arm.q_min, arm.q_max)
    if not np.allclose(ruled, arm.home, rtol=0.0, atol=1e-9):
        starts.append((f"the home rule's ({', '.join(f'{v:.4g}' for v in np.degrees(ruled))}) deg", ruled))
    for start, q_start in starts:
        try:
            placement = _place_from(arm, q_start)
        except PlacementError as err:
            problems.append(f"from {start}, {err}")
            continue
        if problems:
            return replace(placement, start=f"the posture of the home rule of ilc_fmi/arm/posture.py, as no ellipse "
                                            f"fits {problems[0]}")
        return placement
    raise PlacementError(f"{arm.name}: no ellipse fits {'; nor '.join(problems)}; try a home_deg in the arm file "
                         f"at least {MARGIN_DEG:g} deg inside every limit, away from singularities (no joint "
                         "stretched out), with the tool point off the base's z axis")


def _place_from(arm, q_start):
    """The placement from the start posture q_start (rad), or PlacementError saying why none fits."""
    paper = Ellipse()
    home_deg = tuple(float(v) for v in np.degrees(q_start))
    at_home = np.degrees(np.minimum(q_start - arm.q_min, arm.q_max - q_start))
    if np.any(at_home < MARGIN_DEG):
        j = int(np.argmin(at_home))
        raise PlacementError(f"joint {j + 1} is {at_home[j]:.3g} deg from a position limit, inside the margin of "
                             f"{MARGIN_DEG:g} deg")
    holding = np.abs(np.array(arm.rnea(q_start, np.zeros(arm.n), np.zeros(arm.n), arm.p)).ravel()) / arm.tau_max
    if np.any(holding > TORQUE_SHARE):  # no lap, however small, needs less than its start
        j = int(np.argmax(holding))
        raise PlacementError(f"holding the posture takes joint {j + 1} {holding[j]:.0%} of tau_max (at most "
                             f"{TORQUE_SHARE:.0%})")
    problem = None
    for tried in range(1, TRIES + 1):
        scale = SHRINK ** (tried - 1)
        task = EllipseTask(home_deg, round(paper.semi_axis_x * scale, 6), round(paper.semi_axis_y * scale, 6),
                           paper.direction)
        try:
            problem = limit_problem(arm, task_reference(arm, task, SEARCH_STRIDE))
            if problem is None:
                reference = task_reference(arm, task)
                problem = limit_problem(arm, reference)
        except IKError as err:
            problem = str(err)
        if problem is None:
            return Placement(task, reference, *limit_figures(arm, reference), sizes_tried=tried)
    raise PlacementError(f"down to {1e3 * task.semi_axis_x:.0f} x {1e3 * task.semi_axis_y:.0f} mm: {problem}")
