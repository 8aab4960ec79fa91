"""Postures of an arm in numpy, from its joints in the internal form (ilc_fmi.arm.description.Joint): the
home rule of an imported arm, and the check that a chain with massless links still has a positive definite
joint-space mass matrix.

Home rule (`choose_home`): every joint starts at the middle of its limits (limits beyond +-180 deg and
continuous joints read as +-180 deg); then, base to tip and twice over, each joint is moved to whichever of
HOME_CANDIDATES evenly spaced angles across the middle half of that range gives the largest manipulability,
the product of sqrt(sigma^2 + SINGULAR_FLOOR^2) over the singular values sigma of the task Jacobian (the tool
point and its orientation, 6 rows, for 6 joints or more; the tool point alone otherwise), keeping its angle
unless another is better by more than 1e-9 relative. The floor lets a posture singular in several ways (an
arm stretched out with its wrist straight) rank the single-joint moves that undo one of them. So home is at
least a quarter of each joint's range from its limits, away from singularities, and the same for the same
arm.
"""

import numpy as np

HOME_CANDIDATES = 9
HOME_PASSES = 2
SINGULAR_FLOOR = 1e-3  # m or rad
MASS_SAMPLES = 8  # postures besides home at which the mass matrix is checked
MASS_SEED = 0
MASS_TOLERANCE = 1e-10  # smallest eigenvalue of M, relative to its largest, at or below which M is singular


def _axis_rotation(axis, angle):
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def frames(joints, q):
    """Per joint (rotation, origin, axis) of its link's frame and axis in the base frame at q."""
    rotation, origin = np.eye(3), np.zeros(3)
    out = []
    for joint, angle in zip(joints, q):
        origin = origin + rotation @ joint.origin
        fixed = rotation @ joint.rotation
        rotation = fixed @ _axis_rotation(joint.axis, angle + joint.theta_offset)
        out.append((rotation, origin, fixed @ np.asarray(joint.axis, dtype=float)))
    return out


def _jacobian(placed, point, upto):
    """6 x n Jacobian (linear, angular) of a point moved by the first `upto` joints."""
    J = np.zeros((6, len(placed)))
    for i, (_, origin, axis) in enumerate(placed[:upto]):
        J[:3, i], J[3:, i] = np.cross(axis, point - origin), axis
    return J


def tool_jacobian(joints, tool, q):
    """6 x n Jacobian (linear, angular) of the tool point at q."""
    placed = frames(joints, q)
    rotation, origin, _ = placed[-1]
    return _jacobian(placed, origin + rotation @ tool, len(joints))


def manipulability(J):
    """The module's measure of the task rows of the tool Jacobian J: the product of sqrt(sigma^2 + floor^2)."""
    sigma = np.linalg.svd(J[:6 if J.shape[1] >= 6 else 3], compute_uv=False)
    return float(np.prod(np.sqrt(sigma**2 + SINGULAR_FLOOR**2)))


def home_band(q_min, q_max):
    """(middle, half-width of the middle half) per joint, limits read within +-180 deg."""
    lower, upper = np.maximum(q_min, -np.pi), np.minimum(q_max, np.pi)
    return (lower + upper) / 2.0, (upper - lower) / 4.0


def choose_home(jacobian, q_min, q_max):
    """The home posture (rad) of the module's rule; `jacobian(q)` is the tool point's 6 x n Jacobian."""
    middle, half = home_band(np.asarray(q_min, dtype=float), np.asarray(q_max, dtype=float))
    q = middle.copy()
    best = manipulability(jacobian(q))
    for _ in range(HOME_PASSES):
        for i in range(len(q)):
            for angle in middle[i] + half[i] * np.linspace(-1.0, 1.0, HOME_CANDIDATES):
                trial = q.copy()
                trial[i] = angle
                value = manipulability(jacobian(trial))
                if value > best * (1.0 + 1e-9):
                    q, best = trial, value
    return q


def mass_matrix(joints, links, armature, q):
    """The joint-space mass matrix at q of links [(mass, com, inertia about the com)] in their link frames."""
    placed = frames(joints, q)
    M = np.diag(np.asarray(armature, dtype=float))
    for k, ((rotation, origin, _), (mass, com, inertia)) in enumerate(zip(placed, links)):
        J = _jacobian(placed, origin + rotation @ com, k + 1)
        M += mass * J[:3].T @ J[:3] + J[3:].T @ (rotation @ inertia @ rotation.T) @ J[3:]
    return M


def sample_postures(q_min, q_max, home):
    """Home and MASS_SAMPLES postures drawn uniformly within the limits (+-180 deg where they are wider)."""
    lower, upper = np.maximum(q_min, -np.pi), np.minimum(q_max, np.pi)
    rng = np.random.default_rng(MASS_SEED)
    return [np.asarray(home, dtype=float)] + [rng.uniform(lower, upper) for _ in range(MASS_SAMPLES)]


def singular_joint(joints, links, armature, q_min, q_max, home):
    """(joint index, posture) where the mass matrix is not positive definite at home or a sampled posture,
    the joint the one that moves most along its null direction; None where it is positive definite."""
    for q in sample_postures(q_min, q_max, home):
        values, vectors = np.linalg.eigh(mass_matrix(joints, links, armature, q))
        if not values[0] > MASS_TOLERANCE * max(values[-1], 0.0):
            return int(np.argmax(np.abs(vectors[:, 0]))), q
    return None
