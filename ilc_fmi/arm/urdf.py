"""Import a serial chain of a URDF as an arm description file in the "urdf" convention.

The chain runs from a base link (default: the URDF's root link) to a tip link (default: the one leaf that
movable joints reach; where they branch the import stops and asks for a tip). Its revolute and continuous
joints become the arm's joints; every other link below the base is rigidly attached to the joint's body it
hangs from and folded into that body's inertia: links behind fixed joints, and links behind movable joints
off the chain (such as a gripper's fingers), which are locked at position 0. Links above the base, and those
fixed to the base, are the ground and carry no dynamics. Gravity acts along -z of the base link's frame.

Why lxml and not a URDF library: the part of URDF an arm needs is small (links' <inertial>, joints' origin,
axis, limit, dynamics and mimic), lxml is already a dependency, and it lets us choose the parser: no entity
expansion, no network, no huge trees, which a file from elsewhere needs. The URDF libraries on PyPI bring
what an arm file has no use for (urdfpy and yourdfpy: trimesh and mesh loading; urdfpy is no longer
maintained), parse with settings of their own, and report problems in their own words, not one line that
names the joint.

Every problem ends in one UrdfError whose one-line message names the file and, where there is one, the joint
or the link.
"""

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np
from lxml import etree

from ..files.regular import read_regular_file
from ..files.toml_file import toml_string
from ..text.printed import names
from ..text.suggest import did_you_mean
from . import posture
from .description import (
    MAX_ANGLE,
    MAX_AXIS,
    MAX_DRIVE,
    MAX_INERTIA,
    MAX_LENGTH,
    MAX_MASS,
    TRIANGLE_TOLERANCE,
    unit_axis,
    within,
)
from .description import Joint as InternalJoint

MAX_BYTES = 64 * 1024 * 1024  # URDFs with every xacro expanded are a few hundred kB
MAX_JOINTS = 12
MOVABLE = ("revolute", "continuous")
KNOWN_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
NAME = re.compile(r"[a-z0-9_]+")
PSD_TOLERANCE = 1e-12  # relative: a principal moment this far below 0 is CAD rounding
DEGREE_DIGITS = 9  # decimals of the limits in degrees
HOME_DIGITS = 6  # decimals of the home posture in degrees


class UrdfError(ValueError):
    """A URDF that cannot be imported; the message is one line naming the file."""


@dataclass
class Inertial:
    """Mass, centre of mass and inertia about the centre of mass, in some link's frame."""

    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def moved(self, rotation, origin):
        """The same body seen from a frame in which this one's frame has `rotation` and `origin`."""
        return Inertial(self.mass, origin + rotation @ self.com, rotation @ self.inertia @ rotation.T)

    def plus(self, other):
        """Both bodies as one (both in the same frame): the parallel-axis theorem about their common com."""
        for empty, full in ((self, other), (other, self)):
            if empty.mass == 0.0 and not empty.inertia.any():  # a frame without mass: the numbers as they are
                return full
        mass = self.mass + other.mass
        com = (self.mass * self.com + other.mass * other.com) / mass
        inertia = np.zeros((3, 3))
        for part in (self, other):
            d = part.com - com
            inertia += part.inertia + part.mass * (d @ d * np.eye(3) - np.outer(d, d))
        return Inertial(mass, com, inertia)


@dataclass
class Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    element: object  # the <joint> element, for limits and dynamics once the joint is known to be on the chain

    def placement(self):
        """(rotation, origin) of the child link's frame in the parent's at position 0."""
        return rpy_matrix(self.rpy), self.xyz


@dataclass
class ArmJoint:
    """A joint of the imported arm: placement in the previous body's frame, axis, limits, drive."""

    name: str
    type: str
    xyz: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    links: list  # the URDF links of its body, the moved link first
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None
    damping: float = 0.0
    friction: float = 0.0
    inertial: Inertial = field(default_factory=Inertial)


@dataclass
class Chain:
    """What the import found: the joints base to tip, the tool point and where each part came from."""

    file_name: str
    robot_name: str
    base: str
    tip: str
    joints: list
    tool: np.ndarray
    folded: list  # names of the fixed joints folded into a body
    locked: list  # (joint, type) of movable joints off the chain, locked at 0


def rpy_matrix(rpy):
    """URDF's rpy: about the fixed axes X, then Y, then Z, so R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def read_chain(path, base=None, tip=None):
    """The serial chain of the URDF at `path` from `base` to `tip` (link names; None: the defaults)."""
    return _Reader(path).chain(base, tip)


class _Reader:
    def __init__(self, path):
        self.path = path
        self.file_name = os.path.basename(os.fspath(path))
        robot = self._parse()
        self.robot_name = (robot.get("name") or "").strip()
        self.links = {}
        for element in robot.iterchildren("link"):
            name = self._name(element, "link")
            if name in self.links:
                self.fail(f"link {name} is defined twice")
            self.links[name] = element
        if not self.links:
            self.fail("no <link> in <robot>")
        self.joints = {}
        self.parent_joint = {}  # child link -> joint
        self.child_joints = {name: [] for name in self.links}
        for element in robot.iterchildren("joint"):
            joint = self._joint(element)
            if joint.name in self.joints:
                self.fail(f"joint {joint.name} is defined twice")
            for role, link in (("parent", joint.parent), ("child", joint.child)):
                if link not in self.links:
                    self.fail(f"joint {joint.name}: its {role} link {link} is not defined")
            if joint.child in self.parent_joint:
                self.fail(f"link {joint.child} is the child of two joints, {self.parent_joint[joint.child].name} "
                          f"and {joint.name}: not a tree")
            self.joints[joint.name] = joint
            self.parent_joint[joint.child] = joint
            self.child_joints[joint.parent].append(joint)
        roots = [name for name in self.links if name not in self.parent_joint]
        if len(roots) != 1:
            self.fail(f"{len(roots)} root links ({names(roots) or 'a loop of joints'}): a URDF is one tree")
        self.root = roots[0]
        if len(self._below(self.root)) != len(self.links):
            loop = sorted(set(self.links) - set(self._below(self.root)))
            self.fail(f"links {names(loop)} form a loop of joints: not a tree")

    def fail(self, problem):
        raise UrdfError(f"{self.path}: {' '.join(str(problem).split())}")

    # -- reading the file

    def _parse(self):
        try:
            data = read_regular_file(self.path, MAX_BYTES)
        except FileNotFoundError:
            self.fail("no such file")
        except OSError as err:
            self.fail(f"cannot read: {err.strerror or err}")
        parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False, load_dtd=False,
                                 remove_comments=True, remove_pis=True)
        try:
            root = etree.fromstring(data, parser)
        except etree.XMLSyntaxError as err:
            self.fail(f"not XML: {err.msg}")
        if root is None:
            self.fail("not XML: empty document")
        if root.getroottree().docinfo.doctype:  # a URDF has none; its entities are not ours to expand
            self.fail("has a <!DOCTYPE>, which a URDF has not: not read")
        if root.tag != "robot":
            self.fail(f"no <robot>: the document's element is <{root.tag}>")
        return root

    def _name(self, element, what):
        name = element.get("name")
        if not name:
            self.fail(f"a <{what}> without a name (line {element.sourceline})")
        return name

    def _numbers(self, element, attribute, count, default, where, limit):
        """`count` numbers of the attribute, each finite and at most `limit` in size, as the arm file reader
        checks them."""
        text = element.get(attribute) if element is not None else None
        if text is None:
            return np.array(default, dtype=float)
        try:
            values = [float(word) for word in text.split()]
        except ValueError:
            values = []
        if len(values) != count or not all(math.isfinite(v) and abs(v) <= limit for v in values):
            shown = text if len(text) <= 60 else text[:60] + "..."
            self.fail(f"{where}: {attribute}=\"{shown}\" is not {count} finite number{'s' if count > 1 else ''}"
                      + within(limit))
        return np.array(values)

    def _number(self, element, attribute, default, where, limit):
        if element is None or element.get(attribute) is None:
            return default
        return float(self._numbers(element, attribute, 1, [0.0], where, limit)[0])

    def _joint(self, element):
        name = self._name(element, "joint")
        kind = element.get("type")
        where = f"joint {name}"
        if kind not in KNOWN_TYPES:
            self.fail(f"{where}: unknown type {kind!r}")
        ends = []
        for role in ("parent", "child"):
            tag = element.find(role)
            if tag is None or not tag.get("link"):
                self.fail(f"{where}: no <{role} link=...>")
            ends.append(tag.get("link"))
        origin = element.find("origin")
        xyz = self._numbers(origin, "xyz", 3, [0.0, 0.0, 0.0], where + " <origin>", MAX_LENGTH)
        rpy = self._numbers(origin, "rpy", 3, [0.0, 0.0, 0.0], where + " <origin>", MAX_ANGLE)
        axis = self._numbers(element.find("axis"), "xyz", 3, [1.0, 0.0, 0.0], where + " <axis>",  # URDF's default
                             MAX_AXIS)
        return Joint(name, kind, ends[0], ends[1], xyz, rpy, axis, element)

    def _inertial(self, link):
        """The link's <inertial> in its own frame (no <inertial>: no mass)."""
        element = self.links[link].find("inertial")
        if element is None:
            return Inertial()
        where = f"link {link} <inertial>"
        origin = element.find("origin")
        xyz = self._numbers(origin, "xyz", 3, [0.0, 0.0, 0.0], where + " <origin>", MAX_LENGTH)
        rpy = self._numbers(origin, "rpy", 3, [0.0, 0.0, 0.0], where + " <origin>", MAX_ANGLE)
        mass_element = element.find("mass")
        if mass_element is None or mass_element.get("value") is None:
            self.fail(f"{where}: no <mass value=...>")
        mass = self._number(mass_element, "value", 0.0, where + " <mass>", MAX_MASS)
        if mass < 0.0:
            self.fail(f"{where}: mass {mass:g} kg <= 0")
        tensor = element.find("inertia")
        if tensor is None:
            self.fail(f"{where}: no <inertia>")
        moments = {}
        for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
            if tensor.get(key) is None:
                self.fail(f"{where}: <inertia> has no {key}")
            moments[key] = self._number(tensor, key, 0.0, where + " <inertia>", MAX_INERTIA)
        inertia = np.array([[moments["ixx"], moments["ixy"], moments["ixz"]],
                            [moments["ixy"], moments["iyy"], moments["iyz"]],
                            [moments["ixz"], moments["iyz"], moments["izz"]]])
        # a point mass or a thin rod (a zero principal moment) is a body, as long as what it is folded into is one
        moments = np.linalg.eigvalsh(inertia)
        if moments[0] < -PSD_TOLERANCE * max(moments[-1], 0.0):
            self.fail(f"{where}: inertia not positive semi-definite (smallest principal moment {moments[0]:g} kg.m2)")
        if mass == 0.0 and np.any(inertia):
            self.fail(f"{where}: mass 0 kg with a non-zero inertia")
        return Inertial(mass, np.zeros(3), inertia).moved(rpy_matrix(rpy), xyz)

    def _below(self, link):
        """`link` and every link below it, parents before children."""
        order, stack = [], [link]
        while stack:
            name = stack.pop()
            order.append(name)
            stack.extend(j.child for j in reversed(self.child_joints[name]))
            if len(order) > len(self.links):  # a loop below: the caller reports it
                break
        return order

    # -- the chain

    def chain(self, base, tip):
        base = base if base is not None else self.root
        for role, link in (("base", base), ("tip", tip)):
            if link is not None and link not in self.links:
                self.fail(f"no link {link} (--{role}){did_you_mean(link, list(self.links))}")
        tip = tip if tip is not None else self._default_tip(base)
        path = self._path(base, tip)
        movable = [j for j in path if j.type != "fixed"]
        for joint in movable:
            if joint.type not in MOVABLE:
                self.fail(f"joint {joint.name} is {joint.type}: only revolute and continuous joints are imported")
            mimic = joint.element.find("mimic")
            if mimic is not None:
                self.fail(f"joint {joint.name} ({joint.type}) mimics joint {mimic.get('joint')}: mimic joints "
                          "are not imported")
        if not movable:
            self.fail(f"no revolute or continuous joint between {base} and {tip}")
        if len(movable) > MAX_JOINTS:
            self.fail(f"{len(movable)} movable joints between {base} and {tip}: at most {MAX_JOINTS} are imported")
        joints = [self._arm_joint(j) for j in movable]
        on_chain = {j.name: k for k, j in enumerate(movable)}
        folded, locked = [], []
        tool = None
        # every link below the base, with the body it belongs to (-1: the ground) and its placement there
        stack = [(base, -1, np.eye(3), np.zeros(3))]
        while stack:
            link, body, rotation, origin = stack.pop()
            body_frame_is_link = not origin.any() and np.array_equal(rotation, np.eye(3))
            if link == tip:
                tool = origin
            if body >= 0:  # below 0: the ground, fixed to the base
                part = self._inertial(link).moved(rotation, origin)
                joints[body].inertial = joints[body].inertial.plus(part)
                if link != movable[body].child:
                    joints[body].links.append(link)
            for joint in reversed(self.child_joints[link]):
                k = on_chain.get(joint.name)
                if k is not None:
                    # the joint's placement in the frame of the body before it
                    if body_frame_is_link:  # nothing fixed before it: the URDF's numbers as they are
                        joints[k].xyz, joints[k].rpy = joint.xyz, joint.rpy
                    else:
                        r, p = joint.placement()
                        joints[k].xyz, joints[k].rpy = origin + rotation @ p, _rpy(rotation @ r)
                    stack.append((joint.child, k, np.eye(3), np.zeros(3)))
                    continue
                if body >= 0:
                    (folded if joint.type == "fixed" else locked).append(joint)
                r, p = joint.placement()
                stack.append((joint.child, body, rotation @ r, origin + rotation @ p))
        for arm_joint in joints:
            body = f"link {arm_joint.links[0]} (moved by joint {arm_joint.name}) and the links fixed to it"
            for what, values, most, unit in (
                    ("mass", [arm_joint.inertial.mass], MAX_MASS, "kg"),
                    ("centre of mass", arm_joint.inertial.com, MAX_LENGTH, "m"),
                    ("inertia", arm_joint.inertial.inertia.flat, MAX_INERTIA, "kg.m2"),
                    (f"joint {arm_joint.name}'s placement", arm_joint.xyz, MAX_LENGTH, "m")):
                if max(abs(x) for x in values) > most:  # what an arm file may hold
                    self.fail(f"{body}: {what} together beyond {most:g} {unit}")
            if arm_joint.inertial.mass == 0.0:  # its inertia is 0 too: the mass matrix's check below
                continue
            moments = np.linalg.eigvalsh(arm_joint.inertial.inertia)
            if moments[0] <= 0.0:
                self.fail(f"{body}: inertia not positive definite (smallest principal moment {moments[0]:g} kg.m2)")
            if moments[0] + moments[1] < moments[2] - TRIANGLE_TOLERANCE * moments.sum():
                self.fail(f"{body}: principal moments {', '.join(f'{m:g}' for m in moments)} kg.m2 break the "
                          "triangle inequality (no rigid body has them)")
        if max(abs(x) for x in tool) > MAX_LENGTH:
            self.fail(f"link {tip}: its placement in link {joints[-1].links[0]} is beyond {MAX_LENGTH:g} m")
        self._check_mass_matrix(joints)
        order = {name: k for k, name in enumerate(self.joints)}  # the file's order, for the sources
        folded.sort(key=lambda j: order[j.name])
        locked.sort(key=lambda j: order[j.name])
        return Chain(self.file_name, self.robot_name, base, tip, joints, tool,
                     [j.name for j in folded], [(j.name, j.type) for j in locked])

    def _check_mass_matrix(self, joints):
        """Bodies without mass are dynamics only if the joint-space mass matrix stays positive definite: checked
        at the middle of the limits and at posture.MASS_SAMPLES postures within them."""
        if all(j.inertial.mass > 0.0 for j in joints):
            return  # every body has a positive definite inertia: so has the mass matrix
        q_min, q_max = limits(joints)
        singular = posture.singular_joint(internal_joints(joints), [(j.inertial.mass, j.inertial.com,
                                          j.inertial.inertia) for j in joints], np.zeros(len(joints)), q_min,
                                          q_max, posture.home_band(q_min, q_max)[0])
        if singular is not None:
            k, q = singular
            massless = ", ".join(j.links[0] for j in joints if j.inertial.mass == 0.0)
            self.fail(f"joint {joints[k].name}: the joint-space mass matrix is singular at q = "
                      f"({', '.join(f'{v:.3g}' for v in np.degrees(q))}) deg: no mass moves with this joint (links "
                      f"without mass: {massless})")

    def _default_tip(self, base):
        """The last link reached by a movable joint below `base`, if they never branch."""
        has_movable = {}
        for link in reversed(self._below(base)):  # children first
            has_movable[link] = any(j.type != "fixed" or has_movable[j.child] for j in self.child_joints[link])
        link, tip = base, None
        while True:
            onward = [j for j in self.child_joints[link] if j.type != "fixed" or has_movable[j.child]]
            if len(onward) > 1:
                self.fail(f"the chain branches at link {link} (to {names(j.child for j in onward)}): "
                          "choose the tip link with --tip")
            if not onward:
                break
            link = onward[0].child
            if onward[0].type != "fixed":
                tip = link
        if tip is None:
            self.fail(f"no movable joint below link {base}")
        return tip

    def _path(self, base, tip):
        """The joints from `base` down to `tip`."""
        path, link = [], tip
        while link != base:
            joint = self.parent_joint.get(link)
            if joint is None:
                self.fail(f"link {tip} (--tip) is not below link {base} (--base)")
            path.append(joint)
            link = joint.parent
        return path[::-1]

    def _arm_joint(self, joint):
        where = f"joint {joint.name}"
        if np.max(np.abs(joint.axis)) < 1e-12:  # not the norm, whose square may overflow
            self.fail(f"{where}: <axis xyz> is zero")
        arm = ArmJoint(joint.name, joint.type, joint.xyz, joint.rpy, unit_axis(joint.axis), [joint.child])
        limit = joint.element.find("limit")
        if limit is None and joint.type == "revolute":
            self.fail(f"{where} (revolute) has no <limit>")
        if joint.type == "revolute":
            arm.lower = self._number(limit, "lower", 0.0, where + " <limit>", MAX_ANGLE)
            arm.upper = self._number(limit, "upper", 0.0, where + " <limit>", MAX_ANGLE)
            if arm.lower == arm.upper:
                self.fail(f"{where} (revolute): <limit> lower = upper = {arm.lower:g}, no range (a joint that "
                          "turns without limits is continuous)")
            if not arm.lower < arm.upper:
                self.fail(f"{where}: <limit> lower {arm.lower:g} is above upper {arm.upper:g}")
        for key, most in (("velocity", math.radians(MAX_DRIVE)), ("effort", MAX_DRIVE)):  # the arm file's units
            value = self._number(limit, key, 0.0, where + " <limit>", most)
            if value < 0.0:
                self.fail(f"{where}: <limit> {key} {value:g} < 0")
            setattr(arm, key, value if value > 0.0 else None)  # 0 or absent: the URDF states none
        dynamics = joint.element.find("dynamics")
        for key in ("damping", "friction"):
            value = self._number(dynamics, key, 0.0, where + " <dynamics>", MAX_DRIVE)
            if value < 0.0:
                self.fail(f"{where}: <dynamics> {key} {value:g} < 0")
            setattr(arm, key, value)
        return arm


def internal_joints(joints):
    """The ArmJoints in the arm reader's internal form: the urdf convention's placement and axis as they are."""
    return [InternalJoint(j.name, rpy_matrix(j.rpy), j.xyz, tuple(j.axis), 0.0) for j in joints]


def limits(joints):
    """(q_min, q_max) in rad of the ArmJoints, -inf and inf for continuous joints."""
    return (np.array([-np.inf if j.lower is None else j.lower for j in joints]),
            np.array([np.inf if j.upper is None else j.upper for j in joints]))


def _rpy(rotation):
    """URDF rpy angles of a rotation matrix, the inverse of rpy_matrix. Roll comes from what pitch and yaw
    leave, so that it stays exact where yaw and roll turn about the same axis (pitch +-90 deg)."""
    pitch = math.atan2(-rotation[2, 0], math.hypot(rotation[0, 0], rotation[1, 0]))
    yaw = math.atan2(rotation[1, 0], rotation[0, 0])
    rest = rpy_matrix((0.0, pitch, yaw)).T @ rotation
    return np.array([math.atan2(rest[2, 1], rest[1, 1]), pitch, yaw])


def home_posture(chain, home_deg=None):
    """(home in deg per joint, where it comes from): `home_deg` (--home) checked against the limits, else the
    rule of ilc_fmi.arm.posture, rounded to HOME_DIGITS decimals of a degree."""
    q_min, q_max = limits(chain.joints)
    if home_deg is None:
        joints = internal_joints(chain.joints)
        home = posture.choose_home(lambda q: posture.tool_jacobian(joints, chain.tool, q), q_min, q_max)
        return [round(math.degrees(v), HOME_DIGITS) + 0.0 for v in home], (
            "the middle of each joint's limits (within +-180 deg), then moved within the middle half of its range "
            "to the largest manipulability of the task Jacobian (ilc_fmi/arm/posture.py)")
    if len(home_deg) != len(chain.joints):
        raise UrdfError(f"--home: {len(home_deg)} angle(s) for the {len(chain.joints)} joints from link "
                        f"{chain.base} to link {chain.tip}")
    for joint, angle, lower, upper in zip(chain.joints, home_deg, q_min, q_max):
        if not (math.isfinite(angle) and lower <= math.radians(angle) <= upper):
            raise UrdfError(f"--home: joint {joint.name} at {angle:g} deg is outside its limits "
                            f"[{math.degrees(lower):.6g}, {math.degrees(upper):.6g}] deg")
    return [float(v) for v in home_deg], "given by --home"


def _degrees(radians):
    """A URDF angle in degrees, rounded to DEGREE_DIGITS decimals (the radians' last bits are not data)."""
    return repr(round(math.degrees(radians), DEGREE_DIGITS) + 0.0)


def arm_toml(chain, name, home_deg=None):
    """The arm description file (TOML text) of `chain`, named `name`, its home posture `home_deg` (deg per
    joint; None: the rule of ilc_fmi.arm.posture)."""
    if not NAME.fullmatch(name):
        raise UrdfError(f"arm name {name!r}: use lower-case letters, digits and _ only")
    home, home_source = home_posture(chain, home_deg)
    of = chain.file_name + (f" (robot {chain.robot_name})" if chain.robot_name else "")
    no_velocity = [j.name for j in chain.joints if j.velocity is None]
    no_effort = [j.name for j in chain.joints if j.effort is None]
    limits = (f"{chain.file_name}: <limit> lower, upper (none for continuous joints), velocity and effort; "
              f"angles in degrees rounded to {DEGREE_DIGITS} decimals")
    if no_velocity:
        limits += f"; no velocity limit stated (0 or absent) for {', '.join(no_velocity)}"
    if no_effort:
        limits += f"; no effort limit stated (0 or absent) for {', '.join(no_effort)}"
    folded = f"fixed joints folded into the body they hang from: {', '.join(chain.folded)}" if chain.folded else \
        "no fixed joint folded"
    locked = f"; joints off the chain locked at 0 and folded: {', '.join(f'{n} ({t})' for n, t in chain.locked)}" \
        if chain.locked else ""
    lines = [
        _comment(f"Imported from {chain.file_name} by `ilc-fmi arm import`: the chain from link {chain.base} to "
                 f"link {chain.tip}."),
        f"name = {toml_string(name)}",
        f"title = {toml_string(f'{chain.robot_name or name}, imported from {chain.file_name}')}",
        'convention = "urdf"',
        "gravity = 9.81  # along -z of the base link's frame",
        "",
        "[sources]",
        "kinematics = " + toml_string(f"{of}: joint origins (xyz, rpy) and axes from link {chain.base} to link "
                                  f"{chain.tip}"),
        f"limits = {toml_string(limits)}",
        f"home = {toml_string(f'home_deg: {home_source}')}",
        "drive = " + toml_string(f"{chain.file_name}: <dynamics> damping (damping) and friction (coulomb), 0 where "
                             "absent; armature: URDF has none, 0"),
        "",
        "[tool]",
        _comment(f"the origin of the tip link {chain.tip}'s frame, in the frame of link "
                 f"{chain.joints[-1].links[0]} (the last moving link)"),
        f"xyz = {_vector(chain.tool)}",
        f"source = {toml_string(f'{chain.file_name}: the origin of link {chain.tip}')}",
    ]
    for joint, home_deg in zip(chain.joints, home):
        moves = _comment(f"moves link {', '.join(joint.links)}")
        lines += ["", "[[joints]]", f"name = {toml_string(joint.name)}  {moves}",
                  f"xyz = {_vector(joint.xyz)}", f"rpy = {_vector(joint.rpy)}", f"axis = {_vector(joint.axis)}"]
        if joint.type == "continuous":
            lines.append("continuous = true")
        else:
            lines += [f"q_min_deg = {_degrees(joint.lower)}", f"q_max_deg = {_degrees(joint.upper)}"]
        lines.append(f"home_deg = {home_deg!r}")
        lines.append(f"qd_max_deg_s = {_degrees(joint.velocity)}" if joint.velocity is not None else
                     "# qd_max_deg_s = ?  # the URDF states no velocity limit: an arm file needs one")
        lines.append(f"tau_max = {joint.effort!r}" if joint.effort is not None else
                     "# tau_max = ?  # the URDF states no effort limit: an arm file needs one")
        lines += ["armature = 0.0  # URDF has no armature", f"damping = {joint.damping!r}",
                  f"coulomb = {joint.friction!r}"]
    lines += ["", "[inertial_sets.urdf]", f"source = {toml_string(f'{of}: <inertial> of each link; {folded}{locked}')}",
              'frame = "the URDF child link frame of each joint, inertial origins applied"', "links = ["]
    for joint in chain.joints:
        inertia = joint.inertial.inertia
        six = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        lines.append(f"  {{ mass = {joint.inertial.mass!r}, com = {_vector(joint.inertial.com)}, "
                     f"inertia = {_vector(six)} }},  " + _comment(", ".join(joint.links)))
    lines.append("]")
    return "\n".join(lines) + "\n"


def _vector(values):
    return "[" + ", ".join(repr(float(v) + 0.0) for v in values) + "]"  # + 0.0: no -0.0


def _comment(text):
    """A TOML comment of `text` on one line (names from the URDF may hold any character)."""
    return "# " + "".join(c if c.isprintable() else " " for c in text)

