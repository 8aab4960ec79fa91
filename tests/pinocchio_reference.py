"""An independent model of an arm in Pinocchio, built from the same numbers as ours.

Only the numbers come from the project (each joint's placement and axis as the arm file gives them, and a
parameter vector `p`); kinematics and dynamics are Pinocchio's own. Friction is added by hand, since
Pinocchio's algorithms leave it out.
"""

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

import numpy as np
import pinocchio as pin

from ilc_fmi.arm import load_arm
from ilc_fmi.arm.parameters import layout

IIWA = load_arm("iiwa14")


def _raw(arm):
    # the arm's own bytes: its path is where it was first read from, which a test may have left since
    return tomllib.loads(arm.data.decode())


def _fixed_parts(arm):
    """Per joint (placement in the parent's frame as a pin.SE3, axis), and the tool point's placement in the
    last joint's frame, from the arm file's own numbers and the formulas of its convention (not our reader's
    internal form)."""
    raw = _raw(arm)
    rot = {axis: (lambda angle, axis=axis: pin.utils.rotate(axis, angle)) for axis in "xyz"}
    parts, after = [], pin.SE3.Identity()
    for joint in raw["joints"]:
        offset = np.radians(joint.get("theta_offset_deg", 0.0))
        if raw["convention"] == "urdf":
            r, pitch, y = joint.get("rpy", [0.0, 0.0, 0.0])
            rotation = rot["z"](y) @ rot["y"](pitch) @ rot["x"](r)
            axis = np.array(joint.get("axis", [1.0, 0.0, 0.0]), dtype=float)
            parts.append((pin.SE3(rotation, np.array(joint.get("xyz", [0.0, 0.0, 0.0]), dtype=float)),
                          axis / np.linalg.norm(axis)))
            continue
        alpha = np.radians(joint["alpha_deg"])
        z = np.array([0.0, 0.0, 1.0])
        if raw["convention"] == "modified-dh":  # RotX(alpha) TransX(a), then RotZ(q + offset) TransZ(d)
            placement = (pin.SE3(rot["x"](alpha), np.zeros(3)) * pin.SE3(np.eye(3), np.array([joint["a"], 0, 0]))
                         * pin.SE3(rot["z"](offset), np.zeros(3)) * pin.SE3(np.eye(3), np.array([0, 0, joint["d"]])))
            parts.append((placement, z))
        else:  # standard DH: RotZ(q + offset), then TransZ(d) TransX(a) RotX(alpha) before the next joint
            parts.append((after * pin.SE3(rot["z"](offset), np.zeros(3)), z))
            after = (pin.SE3(np.eye(3), np.array([0, 0, joint["d"]])) * pin.SE3(np.eye(3), np.array([joint["a"], 0, 0]))
                     * pin.SE3(rot["x"](alpha), np.zeros(3)))
    return parts, after


def _joint_model(axis):
    if np.allclose(axis, [0.0, 0.0, 1.0], atol=0, rtol=0):
        return pin.JointModelRZ()
    return pin.JointModelRevoluteUnaligned(np.asarray(axis, dtype=float))


def _file_frames(arm):
    """Per link, the placement of the frame the file gives its inertials in, in the frame of its joint:
    for standard DH TransZ(d) TransX(a) RotX(alpha), standard frame i at the link's far end."""
    raw = _raw(arm)
    if raw["convention"] != "standard-dh":
        return [pin.SE3.Identity()] * arm.n
    return [pin.SE3(np.eye(3), np.array([joint["a"], 0, joint["d"]]))
            * pin.SE3(pin.utils.rotate("x", np.radians(joint["alpha_deg"])), np.zeros(3)) for joint in raw["joints"]]


def build_model(p, arm=IIWA):
    """The arm with the inertials, armature, point-mass payload and gravity vector of `p` (inertials and payload
    offset in the arm file's frames, as the FMU's parameters are), joints placed by the arm file's numbers."""
    P = layout(arm)
    parts, _ = _fixed_parts(arm)
    frames = _file_frames(arm)
    model = pin.Model()
    joint = 0
    for i, (placement, axis) in enumerate(parts):
        joint = model.addJoint(joint, _joint_model(axis), placement, f"joint_{i + 1}")
        xx, yy, zz, xy, xz, yz = (p[block][i] for block in P.inertia)
        inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        com = np.array([p[P.com_x][i], p[P.com_y][i], p[P.com_z][i]])
        model.appendBodyToJoint(joint, pin.Inertia(p[P.mass][i], com, inertia), frames[i])
    payload = tool_in_last_joint(arm) + frames[-1].rotation @ p[P.payload_position]
    model.appendBodyToJoint(joint, pin.Inertia(p[P.payload_mass], payload, np.zeros((3, 3))), pin.SE3.Identity())
    model.armature = p[P.armature].copy()
    model.gravity.linear = p[P.gravity].copy()
    return model


def tool_in_last_joint(arm):
    """The file's tool point in the frame of the last joint (for standard DH: past that link's fixed part)."""
    _, after = _fixed_parts(arm)
    return after.act(np.array(_raw(arm)["tool"]["xyz"], dtype=float))


def friction(qd, p, arm=IIWA):
    P = layout(arm)
    return p[P.damping] * qd + p[P.coulomb] * np.tanh(qd / p[P.coulomb_velocity])


def rnea(model, p, q, qd, qdd, arm=IIWA):
    # Pinocchio's rnea, crba and aba include model.armature.
    return pin.rnea(model, model.createData(), q, qd, qdd) + friction(qd, p, arm)


def aba(model, p, q, qd, tau, arm=IIWA):
    return pin.aba(model, model.createData(), q, qd, tau - friction(qd, p, arm))


def tool_point(model, q, arm=IIWA):
    """The tool point in the base frame by Pinocchio's forward kinematics."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return data.oMi[arm.n].act(tool_in_last_joint(arm))


def random_states(count, seed, arm=IIWA):
    rng = np.random.default_rng(seed)
    low = np.where(np.isfinite(arm.q_min), arm.q_min, -np.pi)
    high = np.where(np.isfinite(arm.q_max), arm.q_max, np.pi)
    q = rng.uniform(low, high, (count, arm.n))
    qd = rng.uniform(-arm.qd_max, arm.qd_max, (count, arm.n))
    qdd = rng.uniform(-5.0, 5.0, (count, arm.n))
    return q, qd, qdd
