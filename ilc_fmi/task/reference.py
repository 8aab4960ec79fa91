"""The references: the paper's ellipse for its arm, and a joint-space motion for any other arm.

The paper's reference: an ellipse in the base XY plane -> inverse kinematics -> q_d, qd_d, qdd_d.

The tool point runs once around a small horizontal ellipse in 9.8 s (9665 samples, the paper's
Section IV-A) while the tool keeps the orientation it has at the start posture. The timing law
(constant speed between smooth ramps) starts and ends the lap at rest, so q_d satisfies the
paper's A1 and an arm at rest at q_d(0) satisfies A2.

Inverse kinematics of the redundant arm (6-D task, the iiwa's 7 joints): per sample, one step in the
null space of the task Jacobian towards a preferred posture (which keeps the elbow where the
start posture has it and the joints away from their limits), then damped least-squares Newton
steps on the task alone until the tool position is exact to 1e-10 m; each sample is warm-started
from the previous one.

Velocity and acceleration come, as in the paper, from a low-pass filter: central differences
smoothed by a zero-phase 4th-order Butterworth filter (scipy `filtfilt`) with a 10 Hz cut-off.
The lap's own content lies below 2 Hz, so the filter passes it unchanged and without lag,
while it removes the differentiation noise that the IK's 1e-10 m tolerance would leave.
"""

from dataclasses import dataclass

import numpy as np

from ..arm import DEFAULT_ARM, load_arm
from ..arm.kinematics import kinematics_functions
from .reference_file import Reference

PAPER_ARM = DEFAULT_ARM  # the arm of the paper's experiment, whose start posture the ellipse is placed at


@dataclass(frozen=True)
class Ellipse:
    """A lap of the tool point around an ellipse in the base XY plane, starting at its -y vertex."""

    semi_axis_x: float = 0.105  # m, radial (along the arm's reach at q1 = 0)
    semi_axis_y: float = 0.055  # m, lateral
    direction: int = -1  # +1: the lap first moves outwards, -1: first inwards
    start_posture_deg: tuple = (0.0, 20.6, 0.0, -89.6, 0.0, 75.0, 0.0)
    duration: float = 9.8  # s
    ramp: float = 0.3  # fraction of the lap spent speeding up, and again slowing down
    samples: int = 9665
    filter_cutoff: float = 10.0  # Hz
    filter_order: int = 4


def timing_law(tau, ramp):
    """Lap progress 0 -> 1 over tau in [0, 1]: constant speed between smooth ramps of length `ramp`.

    The speed rises as the quintic blend 10x^3 - 15x^4 + 6x^5 over the first `ramp` of the lap
    and falls likewise over the last, so position, velocity, acceleration and jerk are continuous
    and the lap starts and ends at rest.
    """
    tau = np.asarray(tau, dtype=float)

    def ramp_distance(u):  # distance covered in the first u of a ramp: the blend's integral
        x = u / ramp
        return ramp * x**4 * (2.5 - 3.0 * x + x**2)

    distance = np.where(
        tau < ramp,
        ramp_distance(np.minimum(tau, ramp)),
        np.where(
            tau <= 1.0 - ramp,
            tau - 0.5 * ramp,
            1.0 - ramp - ramp_distance(np.clip(1.0 - tau, 0.0, ramp)),
        ),
    )
    return distance / (1.0 - ramp)


def tool_path(ellipse, start_point, time):
    """Tool positions (N, 3): from `start_point` once around the ellipse, in the start's plane."""
    phase = 2.0 * np.pi * timing_law(time / ellipse.duration, ellipse.ramp)
    path = np.empty((len(time), 3))
    path[:, 0] = start_point[0] + ellipse.direction * ellipse.semi_axis_x * np.sin(phase)
    path[:, 1] = start_point[1] + ellipse.semi_axis_y * (1.0 - np.cos(phase))
    path[:, 2] = start_point[2]
    return path


def _orientation_error(rotation_target, rotation):
    """Rotation vector (base frame) that turns `rotation` into `rotation_target`, small angles."""
    r = rotation_target @ rotation.T
    return 0.5 * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


def solve_ik(arm, path, rotation_target, q_start, q_preferred, *, null_gain=0.1, tol=1e-10, max_iter=50):
    """Joint trajectory (N, n) of `arm` that puts the tool point on `path` with a constant orientation."""
    pose, jacobian = kinematics_functions(arm)
    q = np.array(q_start, dtype=float)
    q_traj = np.empty((len(path), arm.n))
    for k, target in enumerate(path):
        J = np.array(jacobian(q))
        null_space = np.eye(arm.n) - np.linalg.pinv(J) @ J
        q = q + null_space @ (null_gain * (q_preferred - q))
        for _ in range(max_iter):
            p, rotation = (np.array(v) for v in pose(q))
            error = np.concatenate([target - p.ravel(), _orientation_error(rotation_target, rotation)])
            if np.linalg.norm(error) < tol:
                break
            J = np.array(jacobian(q))
            damping = 1e-6
            q = q + J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), error)
        else:
            raise RuntimeError(f"inverse kinematics did not converge at sample {k}: error {np.linalg.norm(error):.3g}")
        if np.any(q < arm.q_min) or np.any(q > arm.q_max):
            raise RuntimeError(f"inverse kinematics left the joint limits at sample {k}")
        q_traj[k] = q
    return q_traj


def lowpass_derivative(signal, dt, cutoff, order):
    """Zero-phase low-pass filtered time derivative of each column of `signal`."""
    from scipy.signal import butter, filtfilt  # here: importing scipy.signal takes over a second

    b, a = butter(order, cutoff, fs=1.0 / dt)
    return filtfilt(b, a, np.gradient(signal, dt, axis=0), axis=0)


def ellipse_reference(ellipse=Ellipse(), arm=PAPER_ARM):
    """The reference for an ellipse lap of the paper's arm: time, q_d, qd_d, qdd_d."""
    arm = load_arm(arm)
    time = np.linspace(0.0, ellipse.duration, ellipse.samples)
    dt = time[1] - time[0]
    q_start = np.radians(ellipse.start_posture_deg)
    pose, _ = kinematics_functions(arm)
    start_point, rotation = (np.array(v) for v in pose(q_start))
    path = tool_path(ellipse, start_point.ravel(), time)
    q_d = solve_ik(arm, path, rotation, q_start, q_start)
    qd_d = lowpass_derivative(q_d, dt, ellipse.filter_cutoff, ellipse.filter_order)
    qdd_d = lowpass_derivative(qd_d, dt, ellipse.filter_cutoff, ellipse.filter_order)
    return Reference(time, q_d, qd_d, qdd_d)


@dataclass(frozen=True)
class JointMotion:
    """A rest-to-rest swing of every joint from the arm's home posture and back, on the paper's time grid:
    q_d = home + amplitude (1 - cos(2 pi t / duration)) / 2, amplitude = min(max_amplitude, a quarter of the
    joint's range), halved on alternate joints so that not all joints swing alike."""

    max_amplitude: float = 0.3  # rad
    duration: float = 9.8  # s
    samples: int = 9665


def joint_motion_reference(arm, motion=JointMotion()):
    """The joint-space reference of `motion` for `arm`, with exact derivatives: time, q_d, qd_d, qdd_d."""
    arm = load_arm(arm)
    time = np.linspace(0.0, motion.duration, motion.samples)
    span = np.where(np.isfinite(arm.q_max - arm.q_min), arm.q_max - arm.q_min, 2.0 * np.pi)
    amplitude = np.minimum(motion.max_amplitude, 0.25 * span) * np.where(np.arange(arm.n) % 2, 0.5, 1.0)
    omega = 2.0 * np.pi / motion.duration
    phase = omega * time[:, None]
    q_d = arm.home + amplitude * 0.5 * (1.0 - np.cos(phase))
    qd_d = amplitude * 0.5 * omega * np.sin(phase)
    qdd_d = amplitude * 0.5 * omega**2 * np.cos(phase)
    return Reference(time, q_d, qd_d, qdd_d)


def default_reference(arm):
    """The reference a scenario of `arm` runs: the paper's ellipse for the paper's arm, else the joint motion."""
    arm = load_arm(arm)
    return ellipse_reference(Ellipse(), arm) if arm.name == PAPER_ARM else joint_motion_reference(arm)


# The paper's Table II: joint position (deg) and velocity (deg/s) ranges along its ellipse.
PAPER_TABLE_II = {
    "q_deg": [(0.00, 9.42), (6.91, 34.30), (-2.21, 2.50), (-106.36, -68.91), (-0.11, 0.75),
              (71.70, 81.77), (-0.61, 11.74)],
    "qd_deg_s": [(-4.49, 5.23), (-10.44, 12.30), (-2.40, 0.76), (-14.52, 17.53), (-0.22, 0.42),
                 (-4.49, 5.23), (-5.60, 3.88)],
    # "input torque range responding to the ellipse path": computed from the desired path, so the
    # inverse dynamics (4) of the paper's own model, tau_ID
    "tau_Nm": [(-0.16, 0.31), (-37.17, -19.40), (-0.36, 0.13), (13.12, 14.09), (-0.32, -0.22), (0.00, 0.06),
               (-0.01, 0.01)],
}


def table_ii(reference):
    """Rows (joint, our q range, paper's q range, our qd range, paper's qd range), degrees."""
    q = np.degrees(reference.q_d)
    qd = np.degrees(reference.qd_d)
    return [
        (i + 1, (q[:, i].min(), q[:, i].max()), PAPER_TABLE_II["q_deg"][i],
         (qd[:, i].min(), qd[:, i].max()), PAPER_TABLE_II["qd_deg_s"][i])
        for i in range(reference.q_d.shape[1])
    ]


def format_torque_column(torques):
    """Table II's torque column beside the inverse dynamics of each named inertial set along q_d.

    `torques` maps a set's name to its tau (N, 7: the paper's arm) along the reference, N.m."""
    names = list(torques)
    lines = ["Table II torque column (the paper's tau_ID along its ellipse) beside each inertial set's "
             "rigid-body inverse dynamics along ours, N.m",
             f"{'joint':>5}  {'paper':>18}" + "".join(f"  {name:>18}" for name in names)]
    for j in range(len(PAPER_TABLE_II["tau_Nm"])):
        lo, hi = PAPER_TABLE_II["tau_Nm"][j]
        cells = [f"[{lo:7.2f}, {hi:7.2f}]"]
        cells += [f"[{t[:, j].min():7.2f}, {t[:, j].max():7.2f}]" for t in torques.values()]
        lines.append(f"{j + 1:>5}  " + "  ".join(f"{c:>18}" for c in cells))
    return "\n".join(lines)


def format_table_ii(reference):
    lines = [
        "Table II: joint ranges along the ellipse, ours vs the paper's",
        f"{'joint':>5}  {'q (deg) ours':>18}  {'paper':>18}  {'qd (deg/s) ours':>18}  {'paper':>18}",
    ]
    for joint, q_ours, q_paper, qd_ours, qd_paper in table_ii(reference):
        cells = [f"[{lo:7.2f}, {hi:7.2f}]" for lo, hi in (q_ours, q_paper, qd_ours, qd_paper)]
        lines.append(f"{joint:>5}  " + "  ".join(f"{c:>18}" for c in cells))
    return "\n".join(lines)
