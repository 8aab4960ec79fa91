"""Read and check an arm description file (arms/NAME.toml) and bring its joints into one internal form.

Whatever the file's convention (modified DH, standard DH, URDF-style origin and axis), joint i becomes a
fixed placement (rotation, origin) in the frame of link i-1 followed by a rotation by q_i about a unit axis.
The inertials stay in the file's frames (`Arm.inertial_frames` places those in the internal ones). Every
problem in a file is one line naming the file and the field (ArmError).
"""

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAX_JOINTS = 12
MAX_ARM_BYTES = 1 << 20
CONVENTIONS = ("modified-dh", "standard-dh", "urdf")
Z_AXIS = (0.0, 0.0, 1.0)
# How far principal moments a <= b <= c may break a + b >= c, relative to the trace: rounding, not a body. The plant
# FMU's C check (TRIANGLE_TOLERANCE in fmu_src/plant/model.c) uses the same, so every arm accepted here initialises.
TRIANGLE_TOLERANCE = 1e-9
_TOP_KEYS = {"name", "title", "convention", "gravity", "sources", "tool", "joints", "inertial_sets"}
_DH_KEYS = {"a", "alpha_deg", "d", "theta_offset_deg"}
_URDF_KEYS = {"xyz", "rpy", "axis"}
_JOINT_KEYS = {"name", "home_deg", "q_min_deg", "q_max_deg", "continuous", "qd_max_deg_s", "tau_max", "armature",
               "damping", "coulomb"}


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

    def number(self, table, key, field, default=None, positive=False, nonnegative=False):
        value = table.get(key, default)
        if value is None:
            self.fail(field, "missing")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            self.fail(field, f"must be a finite number, has {value!r}")
        if positive and value <= 0:
            self.fail(field, f"must be positive, has {value!r}")
        if nonnegative and value < 0:
            self.fail(field, f"must not be negative, has {value!r}")
        return float(value)

    def vector(self, table, key, field, length=3, default=None):
        value = table.get(key, default)
        if value is None:
            self.fail(field, "missing")
        if not (isinstance(value, list) and len(value) == length
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value)):
            self.fail(field, f"must be a list of {length} finite numbers, has {value!r}")
        return np.array(value, dtype=float)

    def text(self, table, key, field, default=None):
        value = table.get(key, default)
        if not isinstance(value, str) or not value.strip():
            self.fail(field, "missing" if value is None else f"must be a non-empty string, has {value!r}")
        return value

    def keys(self, table, known, field):
        if not isinstance(table, dict):
            self.fail(field, f"must be a table, has {table!r}")
        unknown = sorted(set(table) - known)
        if unknown:
            self.fail(field, f"unknown key(s) {unknown}; known: {', '.join(sorted(known))}")


def _joint(check, raw, i, convention):
    where = f"joints[{i + 1}]"
    geometry = _URDF_KEYS if convention == "urdf" else _DH_KEYS
    check.keys(raw, _JOINT_KEYS | geometry, where)
    name = check.text(raw, "name", f"{where}.name")
    if convention == "urdf":
        rotation = rpy_matrix(check.vector(raw, "rpy", f"{where}.rpy", default=[0.0, 0.0, 0.0]))
        origin = check.vector(raw, "xyz", f"{where}.xyz", default=[0.0, 0.0, 0.0])
        axis = check.vector(raw, "axis", f"{where}.axis", default=[1.0, 0.0, 0.0])
        norm = np.linalg.norm(axis)
        if norm < 1e-9:
            check.fail(f"{where}.axis", f"must not be zero, has {raw['axis']!r}")
        axis = tuple(float(v) for v in axis / norm)
        return Joint(name, rotation, origin, axis, 0.0), None
    a = check.number(raw, "a", f"{where}.a")
    alpha = np.radians(check.number(raw, "alpha_deg", f"{where}.alpha_deg"))
    d = check.number(raw, "d", f"{where}.d")
    theta = float(np.radians(check.number(raw, "theta_offset_deg", f"{where}.theta_offset_deg", default=0.0)))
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


def _inertia(check, values, field):
    xx, yy, zz, xy, xz, yz = values
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    eigenvalues = np.linalg.eigvalsh(inertia)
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
        where = f"inertial_sets.{name}"
        check.keys(entry, {"source", "frame", "links"}, where)
        sources[name] = check.text(entry, "source", f"{where}.source")
        links = entry.get("links")
        if not isinstance(links, list) or len(links) != n:
            count = len(links) if isinstance(links, list) else links
            check.fail(f"{where}.links", f"needs one link per joint ({n}), has {count!r}")
        parsed = []
        for i, link in enumerate(links):
            field = f"{where}.links[{i + 1}]"
            check.keys(link, {"mass", "com", "inertia"}, field)
            mass = check.number(link, "mass", f"{field}.mass", positive=True)
            com = check.vector(link, "com", f"{field}.com")
            inertia = _inertia(check, check.vector(link, "inertia", f"{field}.inertia", length=6),
                               f"{field}.inertia")
            parsed.append(Link(mass, com, inertia))
        sets[name] = tuple(parsed)
    return sets, sources


def _limits(check, raws, n):
    def per_joint(key, **kw):
        return np.array([check.number(raw, key, f"joints[{i + 1}].{key}", **kw) for i, raw in enumerate(raws)])

    for i, raw in enumerate(raws):
        if not isinstance(raw.get("continuous", False), bool):
            check.fail(f"joints[{i + 1}].continuous", f"must be true or false, has {raw['continuous']!r}")
    continuous = np.array([raw.get("continuous", False) for raw in raws])
    q_min, q_max = np.full(n, -np.inf), np.full(n, np.inf)
    for i, raw in enumerate(raws):
        if continuous[i] and "q_min_deg" not in raw and "q_max_deg" not in raw:
            continue
        q_min[i] = np.radians(check.number(raw, "q_min_deg", f"joints[{i + 1}].q_min_deg"))
        q_max[i] = np.radians(check.number(raw, "q_max_deg", f"joints[{i + 1}].q_max_deg"))
        if not q_min[i] < q_max[i]:
            check.fail(f"joints[{i + 1}].q_max_deg", f"must exceed q_min_deg ({raw['q_min_deg']!r}), "
                       f"has {raw['q_max_deg']!r}")
    home = np.radians(per_joint("home_deg", default=0.0))
    for i in range(n):
        if not q_min[i] <= home[i] <= q_max[i]:
            check.fail(f"joints[{i + 1}].home_deg", "lies outside [q_min_deg, q_max_deg]")
    return dict(
        home=home, q_min=q_min, q_max=q_max, continuous=continuous,
        qd_max=np.radians(per_joint("qd_max_deg_s", positive=True)),
        tau_max=per_joint("tau_max", positive=True),
        armature=per_joint("armature", default=0.0, nonnegative=True),
        damping=per_joint("damping", default=0.0, nonnegative=True),
        coulomb=per_joint("coulomb", default=0.0, nonnegative=True),
    )


def check_arm(path, spec: dict, data: bytes) -> Arm:
    """The arm that the parsed file `spec` (from `path`, whose bytes are `data`) describes, checked."""
    check = _Checker(path)
    check.keys(spec, _TOP_KEYS, "the file")
    name = check.text(spec, "name", "name")
    if not re.fullmatch(r"[a-z0-9_]+", name):
        check.fail("name", f"must be lower-case letters, digits and _ (it names the FMU files), has {name!r}")
    convention = spec.get("convention")
    if convention not in CONVENTIONS:
        check.fail("convention", f"must be one of {', '.join(CONVENTIONS)}, has {convention!r}")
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
    tool_xyz = check.vector(tool, "xyz", "tool.xyz")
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
    return Arm(
        name=name, title=check.text(spec, "title", "title", default=name), convention=convention, path=Path(path),
        data=data, digest=hashlib.sha256(data).hexdigest(), joints=tuple(joints), tool=tool_xyz,
        gravity=check.number(spec, "gravity", "gravity", default=9.81, positive=True),
        inertial_sets=inertial_sets, inertial_frames=None if frames is None else tuple(frames), sources=set_sources,
        block_sources=block_sources, **_limits(check, raws, n),
    )

