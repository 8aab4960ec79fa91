"""Read and check an arm description file (arms/NAME.toml) and bring its joints into one internal form.

Whatever the file's convention (modified DH, standard DH, URDF-style origin and axis), joint i becomes a
fixed placement (rotation, origin) in the frame of link i-1 followed by a rotation by q_i about a unit axis.
The inertials stay in the file's frames (`Arm.inertial_frames` places those in the internal ones). Every
problem in a file is one line naming the file and the field (ArmError).
"""

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAX_JOINTS = 12
MAX_ARM_BYTES = 1 << 20
CONVENTIONS = ("modified-dh", "standard-dh", "urdf")
Z_AXIS = (0.0, 0.0, 1.0)
# Every number must be finite and within what an arm can physically have, so that no sum or product of them
# overflows (docs/scenarios.md states these ranges; the URDF import checks the same).
MAX_LENGTH = 100.0  # m: placements, DH lengths, centres of mass, the tool point
MAX_MASS = 1e4  # kg
MAX_INERTIA = 1e4  # kg.m2: each inertia component, the armature
MAX_ANGLE_DEG = 36_000.0  # deg: DH angles, limits, home (a hundred turns)
MAX_ANGLE = math.radians(MAX_ANGLE_DEG)  # rad: rpy
MAX_DRIVE = 1e6  # qd_max_deg_s (deg/s), tau_max (N.m), damping (N.m.s/rad), coulomb (N.m)
MAX_GRAVITY = 1e3  # m/s2
MAX_AXIS = math.inf  # only an axis's direction counts: any finite components
# How far principal moments a <= b <= c may break a + b >= c, relative to the trace: rounding, not a body. The plant
# FMU's C check (TRIANGLE_TOLERANCE in fmu_src/plant/model.c) uses the same, so every arm accepted here initialises.
TRIANGLE_TOLERANCE = 1e-9
_TOP_KEYS = {"name", "title", "convention", "gravity", "sources", "tool", "joints", "inertial_sets"}
_DH_KEYS = {"a", "alpha_deg", "d", "theta_offset_deg"}
_URDF_KEYS = {"xyz", "rpy", "axis"}
_JOINT_KEYS = {"name", "home_deg", "q_min_deg", "q_max_deg", "continuous", "qd_max_deg_s", "tau_max", "armature",
               "damping", "coulomb"}
# An inertial set's name becomes a TOML key and value (`ilc-fmi scenario new`) and a --set value: identifier
# characters only, so that it never needs quoting nor can break out of a file the tool writes.
SET_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


class ArmError(ValueError):
    """An arm file that cannot be used; the message is one line naming the file and the field."""


@dataclass(frozen=True)
class Link:
    mass: float
    com: np.ndarray  # (3,) centre of mass in the link's frame, m
    inertia: np.ndarray  # (3, 3) inertia about the centre of mass, kg m^2


@dataclass(frozen=True)
class Joint:
    name: str
    rotation: np.ndarray  # (3, 3) fixed rotation of the joint frame in the parent link's frame
    origin: np.ndarray  # (3,) joint frame origin in the parent link's frame, m
    axis: tuple  # unit axis of the rotation by q, in the joint frame
    theta_offset: float  # added to q before the rotation (the DH conventions' theta offset), rad


# eq=False: an arm is hashed by identity, and load_arm gives one object per file content, so that the
# CasADi functions of an arm can be cached on it.
@dataclass(frozen=True, eq=False)
class Arm:
    name: str
    title: str
    convention: str
    path: Path
    data: bytes  # the file's bytes, packed into the FMUs made from it
    digest: str  # their sha256
    joints: tuple  # Joint per joint, base to tip
    tool: np.ndarray  # (3,) tool point in the last link's frame, m
    home: np.ndarray  # rad
    q_min: np.ndarray  # rad (-inf for a continuous joint)
    q_max: np.ndarray
    continuous: np.ndarray  # bool
    qd_max: np.ndarray  # rad/s
    tau_max: np.ndarray  # N m
    gravity: float  # m/s^2, along -z of the base
    armature: np.ndarray  # reflected rotor inertia, kg m^2
    damping: np.ndarray  # viscous joint friction, N m s/rad
    coulomb: np.ndarray  # Coulomb friction, N m
    inertial_sets: dict  # name -> tuple[Link, ...] as the file gives them; the first is the default
    # Per link, (rotation, origin) of the file's frame of link i in its internal frame (standard DH: standard
    # frame i, at the link's far end); None where they coincide (modified DH, URDF). The dynamics move the
    # inertials and the payload position from the file's frames, so that parameters keep the file's numbers.
    inertial_frames: tuple | None
    sources: dict  # inertial set name -> its source text
    block_sources: dict  # "kinematics", "limits", "drive", "tool" -> source text
    home_source: str = ""  # what home is when it is not the file's (a plant FMU built beside a reference)

    @property
    def n(self) -> int:
        """The number of joints: the one place it is read from."""
        return len(self.joints)

    @property
    def default_set(self) -> str:
        return next(iter(self.inertial_sets))


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def finite_float(value):
    """The float of a TOML number (its integers are 64-bit: toml_file), or None for a bool, a non-number, inf
    or nan."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def shown(value, limit=60):
    """`value` as a message shows it, cut to about `limit` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def within(limit):
    """' within +-limit' for a message, '' for no limit."""
    return f" within +-{limit:g}" if math.isfinite(limit) else ""


def unit_axis(axis):
    """`axis` (finite, not zero) scaled to length 1; scaled by its largest component first, so that no square
    overflows."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.max(np.abs(axis))
    return axis / np.linalg.norm(axis)


def rpy_matrix(rpy):
    """URDF's fixed-axis roll, pitch, yaw: Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


class _Checker:
    """Typed access to the file's fields, each failure one ArmError naming the file and the field."""

    def __init__(self, path):
        self.path = path

    def fail(self, field, problem):
        raise ArmError(f"{self.path}: {field}: {problem}")

    def number(self, table, key, field, limit, default=None, positive=False, nonnegative=False):
        """The number at `key`, finite and at most `limit` in size."""
        value = table.get(key, default)
        if value is None:
            self.fail(field, "missing")
        number = finite_float(value)
        if number is None or abs(number) > limit:
            self.fail(field, f"must be a finite number{within(limit)}, has {shown(value)}")
        if positive and number <= 0:
            self.fail(field, f"must be positive, has {shown(value)}")
        if nonnegative and number < 0:
            self.fail(field, f"must not be negative, has {shown(value)}")
        return number

    def vector(self, table, key, field, limit, length=3, default=None):
        """The list of `length` numbers at `key`, each finite and at most `limit` in size."""
        value = table.get(key, default)
        if value is None:
            self.fail(field, "missing")
        numbers = [finite_float(v) for v in value] if isinstance(value, list) and len(value) == length else None
        if numbers is None or any(v is None or abs(v) > limit for v in numbers):
            self.fail(field, f"must be a list of {length} finite numbers{within(limit)}, has {shown(value)}")
        return np.array(numbers)

    def text(self, table, key, field, default=None):
        value = table.get(key, default)
        if not isinstance(value, str) or not value.strip():
            self.fail(field, "missing" if value is None else f"must be a non-empty string, has {shown(value)}")
        control = next((c for c in value if c < " " and c not in "\t\n\r"), None)
        if control is not None:  # the FMUs' XML cannot hold one, and on a terminal it is an escape sequence
            self.fail(field, f"must not hold the control character U+{ord(control):04X}")
        return value

    def keys(self, table, known, field):
        if not isinstance(table, dict):
            self.fail(field, f"must be a table, has {shown(table)}")
        unknown = sorted(set(table) - known)
        if unknown:
            self.fail(field, f"unknown key(s) {unknown}; known: {', '.join(sorted(known))}")


def _joint(check, raw, i, convention):
    where = f"joints[{i + 1}]"
    geometry = _URDF_KEYS if convention == "urdf" else _DH_KEYS
    check.keys(raw, _JOINT_KEYS | geometry, where)
    name = check.text(raw, "name", f"{where}.name")
    if convention == "urdf":
        rotation = rpy_matrix(check.vector(raw, "rpy", f"{where}.rpy", MAX_ANGLE, default=[0.0, 0.0, 0.0]))
        origin = check.vector(raw, "xyz", f"{where}.xyz", MAX_LENGTH, default=[0.0, 0.0, 0.0])
        axis = check.vector(raw, "axis", f"{where}.axis", MAX_AXIS, default=[1.0, 0.0, 0.0])
        if np.max(np.abs(axis)) < 1e-9:  # not the norm, whose square may overflow
            check.fail(f"{where}.axis", f"must not be zero, has {shown(raw['axis'])}")
        axis = tuple(float(v) for v in unit_axis(axis))
        return Joint(name, rotation, origin, axis, 0.0), None
    a = check.number(raw, "a", f"{where}.a", MAX_LENGTH)
    alpha = np.radians(check.number(raw, "alpha_deg", f"{where}.alpha_deg", MAX_ANGLE_DEG))
    d = check.number(raw, "d", f"{where}.d", MAX_LENGTH)
    theta = float(np.radians(check.number(raw, "theta_offset_deg", f"{where}.theta_offset_deg", MAX_ANGLE_DEG,
                                          default=0.0)))
    if convention == "modified-dh":
        # RotX(alpha) TransX(a) then RotZ(q + theta) TransZ(d): TransZ commutes with RotZ, so the joint frame
        # sits at RotX(alpha) (a, 0, d) with the rotation RotX(alpha), exactly as the paper's table is used.
        rotation = _rot_x(alpha)
        return Joint(name, rotation, rotation @ np.array([a, 0.0, d]), Z_AXIS, theta), None
    # standard-dh: the joint turns about z of the previous standard frame; what follows the rotation,
    # TransZ(d) TransX(a) RotX(alpha), is fixed in link i (returned to place link i's standard frame in it).
    after = (_rot_x(alpha), np.array([a, 0.0, d]))  # standard frame i in link i's frame
    return Joint(name, np.eye(3), np.zeros(3), Z_AXIS, theta), after


def _standard_dh_placements(joints, afters):
    """Standard DH: the fixed part after joint i, X_i = (RotX(alpha_i), (a_i, 0, d_i)), places standard frame i
    in link i; it becomes joint i+1's placement, and X_n is left to place the tool."""
    return [joints[0]] + [Joint(joint.name, rotation, origin, joint.axis, joint.theta_offset)
                          for joint, (rotation, origin) in zip(joints[1:], afters[:-1])]


def _inertia(check, values, field, massless=False):
    """A rigid body's inertia: positive definite, within the triangle inequality; a link without mass (a
    frame, or a lumped inertia as the Robotics Toolbox's Puma 560 link 1) any positive semi-definite one."""
    xx, yy, zz, xy, xz, yz = values
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    eigenvalues = np.linalg.eigvalsh(inertia)
    if massless:
        if eigenvalues[0] < -1e-12 * max(eigenvalues[-1], 0.0):
            check.fail(field, f"must be positive semi-definite, has eigenvalues {eigenvalues.tolist()}")
        return inertia
    if eigenvalues[0] <= 0:
        check.fail(field, f"must be positive definite, has eigenvalues {eigenvalues.tolist()}")
    a, b, c = eigenvalues
    if a + b - c <= -TRIANGLE_TOLERANCE * (a + b + c):
        check.fail(field, f"breaks the triangle inequality of principal moments {eigenvalues.tolist()}")
    return inertia


def _inertial_sets(check, raw, n):
    if not isinstance(raw, dict) or not raw:
        check.fail("inertial_sets", "needs at least one named set ([inertial_sets.NAME])")
    sets, sources = {}, {}
    for name, entry in raw.items():
        if not SET_NAME.fullmatch(name):
            check.fail("inertial_sets", f"a set's name is a letter or _, then letters, digits and _ (at most 64), "
                       f"has {shown(name)}")
        where = f"inertial_sets.{name}"
        check.keys(entry, {"source", "frame", "links"}, where)
        sources[name] = check.text(entry, "source", f"{where}.source")
        links = entry.get("links")
        if not isinstance(links, list) or len(links) != n:
            count = len(links) if isinstance(links, list) else links
            check.fail(f"{where}.links", f"needs one link per joint ({n}), has {shown(count)}")
        parsed = []
        for i, link in enumerate(links):
            field = f"{where}.links[{i + 1}]"
            check.keys(link, {"mass", "com", "inertia"}, field)
            mass = check.number(link, "mass", f"{field}.mass", MAX_MASS, nonnegative=True)
            com = check.vector(link, "com", f"{field}.com", MAX_LENGTH)
            inertia = _inertia(check, check.vector(link, "inertia", f"{field}.inertia", MAX_INERTIA, length=6),
                               f"{field}.inertia", massless=mass == 0.0)
            parsed.append(Link(mass, com, inertia))
        sets[name] = tuple(parsed)
    return sets, sources


def _limits(check, raws, n):
    def per_joint(key, limit, **kw):
        return np.array([check.number(raw, key, f"joints[{i + 1}].{key}", limit, **kw)
                         for i, raw in enumerate(raws)])

    for i, raw in enumerate(raws):
        if not isinstance(raw.get("continuous", False), bool):
            check.fail(f"joints[{i + 1}].continuous", f"must be true or false, has {shown(raw['continuous'])}")
    continuous = np.array([raw.get("continuous", False) for raw in raws])
    q_min, q_max = np.full(n, -np.inf), np.full(n, np.inf)
    for i, raw in enumerate(raws):
        if continuous[i] and "q_min_deg" not in raw and "q_max_deg" not in raw:
            continue
        q_min[i] = np.radians(check.number(raw, "q_min_deg", f"joints[{i + 1}].q_min_deg", MAX_ANGLE_DEG))
        q_max[i] = np.radians(check.number(raw, "q_max_deg", f"joints[{i + 1}].q_max_deg", MAX_ANGLE_DEG))
        if not q_min[i] < q_max[i]:
            check.fail(f"joints[{i + 1}].q_max_deg", f"must exceed q_min_deg ({shown(raw['q_min_deg'])}), "
                       f"has {shown(raw['q_max_deg'])}")
    home = np.radians(per_joint("home_deg", MAX_ANGLE_DEG, default=0.0))
    for i in range(n):
        if not q_min[i] <= home[i] <= q_max[i]:
            check.fail(f"joints[{i + 1}].home_deg", "lies outside [q_min_deg, q_max_deg]")
    return dict(
        home=home, q_min=q_min, q_max=q_max, continuous=continuous,
        qd_max=np.radians(per_joint("qd_max_deg_s", MAX_DRIVE, positive=True)),
        tau_max=per_joint("tau_max", MAX_DRIVE, positive=True),
        armature=per_joint("armature", MAX_INERTIA, default=0.0, nonnegative=True),
        damping=per_joint("damping", MAX_DRIVE, default=0.0, nonnegative=True),
        coulomb=per_joint("coulomb", MAX_DRIVE, default=0.0, nonnegative=True),
    )


def internal_bodies(links, frames):
    """(mass, com, inertia) of each link in the frame its joint's placements are in: the file's own, or with
    `frames` (an arm's inertial_frames, standard DH) moved from the file's frame i into the internal one."""
    bodies = [(link.mass, link.com, link.inertia) for link in links]
    if frames is None:
        return bodies
    return [(mass, rotation @ com + origin, rotation @ inertia @ rotation.T)
            for (mass, com, inertia), (rotation, origin) in zip(bodies, frames)]


def _check_mass_matrix(check, set_name, links, joints, limits, frames):
    """With links without mass, the joint-space mass matrix (armature included) must stay positive definite:
    checked at home and at posture.MASS_SAMPLES postures within the limits. `frames` (standard DH) place each
    link's file frame in its internal one, where the joints' placements are."""
    if all(link.mass > 0.0 for link in links):
        return  # every link a rigid body with a positive definite inertia: so is the mass matrix
    from .posture import singular_joint

    singular = singular_joint(joints, internal_bodies(links, frames), limits["armature"], limits["q_min"],
                              limits["q_max"], limits["home"])
    if singular is not None:
        k, q = singular
        check.fail(f"inertial_sets.{set_name}", f"the joint-space mass matrix is singular at q = "
                   f"({', '.join(f'{v:.3g}' for v in np.degrees(q))}) deg: nothing with mass or inertia moves with "
                   f"joint {k + 1} ({joints[k].name})")


def check_arm(path, spec: dict, data: bytes) -> Arm:
    """The arm that the parsed file `spec` (from `path`, whose bytes are `data`) describes, checked."""
    check = _Checker(path)
    check.keys(spec, _TOP_KEYS, "the file")
    name = check.text(spec, "name", "name")
    if not re.fullmatch(r"[a-z0-9_]+", name):
        check.fail("name", f"must be lower-case letters, digits and _ (it names the FMU files), has {shown(name)}")
    convention = spec.get("convention")
    if convention not in CONVENTIONS:
        check.fail("convention", f"must be one of {', '.join(CONVENTIONS)}, has {shown(convention)}")
    sources = spec.get("sources", {})
    check.keys(sources, {"kinematics", "limits", "drive", "home"}, "sources")
    block_sources = {key: check.text(sources, key, f"sources.{key}") for key in ("kinematics", "limits", "drive")}
    if "home" in sources:  # optional: where the home posture comes from, when it is not the kinematics' source
        block_sources["home"] = check.text(sources, "home", "sources.home")
    tool = spec.get("tool", {})
    check.keys(tool, {"xyz", "source"}, "tool")
    block_sources["tool"] = check.text(tool, "source", "tool.source")
    raws = spec.get("joints")
    if not isinstance(raws, list) or not 1 <= len(raws) <= MAX_JOINTS:
        count = len(raws) if isinstance(raws, list) else "none"
        check.fail("joints", f"needs 1 to {MAX_JOINTS} joints ([[joints]] tables), has {count}")
    n = len(raws)
    parsed = [_joint(check, raw, i, convention) for i, raw in enumerate(raws)]
    joints = [joint for joint, _ in parsed]
    tool_xyz = check.vector(tool, "xyz", "tool.xyz", MAX_LENGTH)
    frames = None
    if convention == "standard-dh":
        afters = [after for _, after in parsed]
        joints = _standard_dh_placements(joints, afters)
        frames = afters
        tool_xyz = afters[-1][0] @ tool_xyz + afters[-1][1]
    names = [joint.name for joint in joints]
    if len(set(names)) != n:
        check.fail("joints", f"joint names must differ, has {names}")
    inertial_sets, set_sources = _inertial_sets(check, spec.get("inertial_sets"), n)
    limits = _limits(check, raws, n)
    for set_name, links in inertial_sets.items():
        _check_mass_matrix(check, set_name, links, joints, limits, frames)
    return Arm(
        name=name, title=check.text(spec, "title", "title", default=name), convention=convention, path=Path(path),
        data=data, digest=hashlib.sha256(data).hexdigest(), joints=tuple(joints), tool=tool_xyz,
        gravity=check.number(spec, "gravity", "gravity", MAX_GRAVITY, default=9.81, positive=True),
        inertial_sets=inertial_sets, inertial_frames=None if frames is None else tuple(frames), sources=set_sources,
        block_sources=block_sources, **limits,
    )

