"""Rigid-body dynamics of an arm in CasADi, with the physical parameters symbolic.

    M(q) qdd + C(q, qd) qd + G(q) + tau_friction(qd) = tau          (paper, eq. 1)

The paper folds friction into G; here it is a term of its own so that G is the pure gravity
vector. Every function takes the parameter vector `p` of `parameters.py`, so one set of
expressions serves any inertial set, friction, payload, armature and gravity vector of the arm.
Names follow Pinocchio: `rnea` (inverse dynamics), `crba` (joint-space inertia matrix),
`generalized_gravity`, `coriolis_matrix`, and `forward_dynamics` in the role of `aba`.
"""

from functools import cache

import casadi as ca

from .description import Z_AXIS
from .kinematics import joint_placement, joint_rotation
from .parameters import layout


def _links(arm, p):
    """Per-link (mass, centre of mass, inertia about the centre of mass) in the internal link frames, from `p`,
    which gives them in the arm file's frames."""
    at = layout(arm)
    links = []
    for i in range(arm.n):
        xx, yy, zz, xy, xz, yz = (p[block][i] for block in at.inertia)
        inertia = ca.vertcat(ca.horzcat(xx, xy, xz), ca.horzcat(xy, yy, yz), ca.horzcat(xz, yz, zz))
        com = ca.vertcat(p[at.com_x][i], p[at.com_y][i], p[at.com_z][i])
        if arm.inertial_frames is not None:
            rotation, origin = (ca.DM(part) for part in arm.inertial_frames[i])
            com, inertia = rotation @ com + origin, rotation @ inertia @ rotation.T
        links.append((p[at.mass][i], com, inertia))
    return links


def _payload_offset(arm, p):
    """The payload's position from the tool point in the last internal frame; `p` gives it along the axes of
    the file's frame n."""
    offset = p[layout(arm).payload_position]
    return offset if arm.inertial_frames is None else ca.DM(arm.inertial_frames[-1][0]) @ offset


def friction_torque(arm, qd, p):
    """Viscous plus smooth Coulomb friction: damping qd + coulomb tanh(qd / coulomb_velocity)."""
    at = layout(arm)
    damping, coulomb = p[at.damping], p[at.coulomb]
    return damping * qd + coulomb * ca.tanh(qd / p[at.coulomb_velocity])


def _along(vector, axis):
    """The component of `vector` along the unit `axis` (for z: the element itself)."""
    return vector[2] if tuple(axis) == Z_AXIS else ca.dot(vector, ca.DM(axis))


def rnea(arm, q, qd, qdd, p):
    """Joint torques for a motion: recursive Newton-Euler in the link frames (Craig's form).

    Includes the armature (reflected rotor inertia), friction and the payload, a point mass
    `payload_mass` held at the tool point plus `payload_x/y/z` in the last link's frame.
    """
    at, n_joints = layout(arm), arm.n
    axes = [ca.DM(list(joint.axis)) for joint in arm.joints]
    placements = [joint_placement(arm, i) for i in range(n_joints)]
    rotations = [ca.DM(placements[i][0]) @ joint_rotation(arm, i, q[i]) for i in range(n_joints)]
    links = _links(arm, p)
    payload_point = ca.vertcat(*arm.tool) + _payload_offset(arm, p)

    # Outward pass: velocities and accelerations; the base accelerates against gravity and may turn
    # with the angular acceleration base_alpha about its horizontal axes (its angular velocity, which
    # would add terms of second order in a small rocking, is left out).
    w, wd, vd = ca.DM.zeros(3), ca.vertcat(p[at.base_alpha], 0.0), -p[at.gravity]
    forces, moments = [], []
    for i in range(n_joints):
        z = axes[i]
        rot_t, origin = rotations[i].T, ca.DM(placements[i][1])
        vd = rot_t @ (ca.cross(wd, origin) + ca.cross(w, ca.cross(w, origin)) + vd)
        w_parent = rot_t @ w
        w = w_parent + qd[i] * z
        wd = rot_t @ wd + ca.cross(w_parent, qd[i] * z) + qdd[i] * z
        mass, com, inertia = links[i]
        force = mass * (ca.cross(wd, com) + ca.cross(w, ca.cross(w, com)) + vd)
        moment = inertia @ wd + ca.cross(w, inertia @ w) + ca.cross(com, force)
        if i == n_joints - 1:
            r = payload_point
            payload_force = p[at.payload_mass] * (ca.cross(wd, r) + ca.cross(w, ca.cross(w, r)) + vd)
            force = force + payload_force
            moment = moment + ca.cross(r, payload_force)
        forces.append(force)
        moments.append(moment)

    # Inward pass: the wrench each joint transmits, projected on its axis.
    tau = [None] * n_joints
    f, n = ca.DM.zeros(3), ca.DM.zeros(3)
    for i in reversed(range(n_joints)):
        if i < n_joints - 1:
            rot_child, origin_child = rotations[i + 1], ca.DM(placements[i + 1][1])
            f_child = rot_child @ f
            n = moments[i] + rot_child @ n + ca.cross(origin_child, f_child)
            f = forces[i] + f_child
        else:
            f, n = forces[i], moments[i]
        tau[i] = _along(n, arm.joints[i].axis)
    tau = ca.vertcat(*tau)
    return tau + p[at.armature] * qdd + friction_torque(arm, qd, p)


def _ldl_solve(M, b):
    """Solve M x = b for symmetric positive definite M by an unpivoted LDL^T factorisation."""
    n = M.shape[0]
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = M[j, j] - sum(L[j][k] ** 2 * D[k] for k in range(j))
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum(L[i][k] * L[j][k] * D[k] for k in range(j))) / D[j]
    y = [None] * n
    for i in range(n):
        y[i] = b[i] - sum(L[i][k] * y[k] for k in range(i))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = y[i] / D[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))
    return ca.vertcat(*x)


def _symbols(arm):
    return (
        ca.SX.sym("q", arm.n),
        ca.SX.sym("qd", arm.n),
        ca.SX.sym("qdd", arm.n),
        ca.SX.sym("p", layout(arm).size),
    )


@cache
def dynamics_functions(arm):
    """CasADi functions of the model, each with named inputs and outputs.

    rnea(q, qd, qdd, p) -> tau; crba(q, p) -> M; generalized_gravity(q, p) -> G;
    coriolis_matrix(q, qd, p) -> C; friction(qd, p) -> tau_f;
    forward_dynamics(q, qd, tau, p) -> qdd.
    """
    n_joints = arm.n
    q, qd, qdd, p = _symbols(arm)
    tau_sym = ca.SX.sym("tau", n_joints)
    zero = ca.SX.zeros(n_joints)

    tau = rnea(arm, q, qd, qdd, p)
    M = ca.jacobian(tau, qdd)  # exact: the torque is linear in qdd
    M = ca.substitute(M, ca.vertcat(qd, qdd), ca.vertcat(zero, zero))
    G = rnea(arm, q, zero, zero, p) - friction_torque(arm, zero, p)
    bias = rnea(arm, q, qd, zero, p)  # C qd + G + friction
    qdd_fd = _ldl_solve(M, tau_sym - bias)

    # Christoffel symbols of the first kind make (1/2) dM/dt - C skew-symmetric (property P2).
    dM = [ca.jacobian(M[:, j], q) for j in range(n_joints)]  # dM[j][i, k] = dM_ij / dq_k
    C = ca.SX.zeros(n_joints, n_joints)
    for i in range(n_joints):
        for j in range(n_joints):
            C[i, j] = 0.5 * sum(
                (dM[j][i, k] + dM[k][i, j] - dM[j][k, i]) * qd[k] for k in range(n_joints)
            )

    return {
        "rnea": ca.Function("rnea", [q, qd, qdd, p], [tau], ["q", "qd", "qdd", "p"], ["tau"]),
        "crba": ca.Function("crba", [q, p], [M], ["q", "p"], ["M"]),
        "generalized_gravity": ca.Function("generalized_gravity", [q, p], [G], ["q", "p"], ["G"]),
        "coriolis_matrix": ca.Function(
            "coriolis_matrix", [q, qd, p], [C], ["q", "qd", "p"], ["C"]
        ),
        "friction": ca.Function("friction", [qd, p], [friction_torque(arm, qd, p)], ["qd", "p"], ["tau_f"]),
        "forward_dynamics": ca.Function(
            "forward_dynamics", [q, qd, tau_sym, p], [qdd_fd], ["q", "qd", "tau", "p"], ["qdd"]
        ),
    }
