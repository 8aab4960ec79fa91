"""The physical parameter vector `p` that the dynamics of an arm take as a symbolic input.

One flat vector serves both the plant (any set, changed at run time through FMU parameters) and the
controller (the nominal set). Its layout depends on the arm's number of joints n only: the ten link
blocks mass[1..n], com_x[1..n], ..., I_yz[1..n], then armature, damping and coulomb per joint, then the
scalars. The order here is the order of the FMU's parameter variables, so this table is the single place
that defines them.
"""

from dataclasses import dataclass
from functools import cache

import numpy as np


@dataclass(frozen=True)
class Parameter:
    name: str  # FMI variable name
    unit: str
    description: str


LINK_FIELDS = [
    ("mass", "kg", "Mass"),
    ("com_x", "m", "Centre of mass x in the arm file's frame of the link"),
    ("com_y", "m", "Centre of mass y in the arm file's frame of the link"),
    ("com_z", "m", "Centre of mass z in the arm file's frame of the link"),
    ("I_xx", "kg.m2", "Inertia about the centre of mass, xx"),
    ("I_yy", "kg.m2", "Inertia about the centre of mass, yy"),
    ("I_zz", "kg.m2", "Inertia about the centre of mass, zz"),
    ("I_xy", "kg.m2", "Inertia about the centre of mass, xy"),
    ("I_xz", "kg.m2", "Inertia about the centre of mass, xz"),
    ("I_yz", "kg.m2", "Inertia about the centre of mass, yz"),
]
JOINT_FIELDS = [
    ("armature", "kg.m2", "Reflected rotor inertia"),
    ("damping", "N.m.s/rad", "Viscous friction"),
    ("coulomb", "N.m", "Coulomb friction"),
]


def _scalars(n):
    return [
        Parameter("coulomb_velocity", "rad/s", "Velocity scale of the smooth (tanh) Coulomb friction"),
        Parameter("payload_mass", "kg", "Point-mass payload"),
        Parameter("payload_x", "m", f"Payload position from the tool point along x{n} (the arm file's frame {n})"),
        Parameter("payload_y", "m", f"Payload position from the tool point along y{n}"),
        Parameter("payload_z", "m", f"Payload position from the tool point along z{n}"),
        Parameter("gravity_x", "m/s2", "Gravity vector in the base frame, x"),
        Parameter("gravity_y", "m/s2", "Gravity vector in the base frame, y"),
        Parameter("gravity_z", "m/s2", "Gravity vector in the base frame, z"),
        Parameter("base_alpha_x", "rad/s2", "Angular acceleration of the base about its x axis (a rocking platform)"),
        Parameter("base_alpha_y", "rad/s2", "Angular acceleration of the base about its y axis (a rocking platform)"),
    ]


@dataclass(frozen=True)
class Layout:
    """Where each quantity sits in `p` for an arm of n joints: slices of n (per link or joint) or indices."""

    n: int
    parameters: tuple  # Parameter, in the order of p

    def __post_init__(self):
        index = {p.name: i for i, p in enumerate(self.parameters)}
        block = {stem: slice(index[f"{stem}[1]"], index[f"{stem}[1]"] + self.n)
                 for stem, _, _ in LINK_FIELDS + JOINT_FIELDS}
        values = dict(
            index=index, mass=block["mass"], com_x=block["com_x"], com_y=block["com_y"], com_z=block["com_z"],
            inertia=tuple(block[s] for s in ("I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz")),
            armature=block["armature"], damping=block["damping"], coulomb=block["coulomb"],
            coulomb_velocity=index["coulomb_velocity"], payload_mass=index["payload_mass"],
            payload_position=slice(index["payload_x"], index["payload_x"] + 3),
            gravity=slice(index["gravity_x"], index["gravity_x"] + 3),
            base_alpha=slice(index["base_alpha_x"], index["base_alpha_x"] + 2),
        )
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @property
    def size(self) -> int:
        return len(self.parameters)

    @property
    def link_parameters(self) -> tuple:
        """The inertial parameters (the ten link blocks), the ones an inertial set gives."""
        return self.parameters[: len(LINK_FIELDS) * self.n]


@cache
def joint_layout(n) -> Layout:
    """The layout for n joints (use `layout(arm)`; this is for tables sized before an arm is at hand)."""
    joints = range(1, n + 1)
    parameters = (
        [Parameter(f"{stem}[{i}]", unit, f"{text}, link {i}") for stem, unit, text in LINK_FIELDS for i in joints]
        + [Parameter(f"{stem}[{i}]", unit, f"{text}, joint {i}") for stem, unit, text in JOINT_FIELDS for i in joints]
        + _scalars(n)
    )
    return Layout(n, tuple(parameters))


def layout(arm) -> Layout:
    """The parameter layout of `arm`."""
    return joint_layout(arm.n)


def parameter_vector(
    arm,
    inertial_set=None,
    *,
    armature=0.0,
    damping=0.0,
    coulomb=0.0,
    coulomb_velocity=0.02,
    payload_mass=0.0,
    payload_position=(0.0, 0.0, 0.0),
    gravity=None,
):
    """The parameter vector of `arm` for one of its inertial sets (default: its first) plus drive and load terms.

    Scalars broadcast over the joints. With the defaults this is the nominal rigid arm:
    no armature, no friction, no payload, gravity along -z.
    """
    inertial_set = arm.default_set if inertial_set is None else inertial_set
    if inertial_set not in arm.inertial_sets:
        known = ", ".join(sorted(arm.inertial_sets))
        raise ValueError(f"unknown inertial set {inertial_set!r} of {arm.name} (known: {known})")
    links = arm.inertial_sets[inertial_set]
    at = layout(arm)
    p = np.zeros(at.size)
    p[at.mass] = [link.mass for link in links]
    for block, axis in zip((at.com_x, at.com_y, at.com_z), range(3)):
        p[block] = [link.com[axis] for link in links]
    for block, (r, c) in zip(at.inertia, ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        p[block] = [link.inertia[r, c] for link in links]
    p[at.armature] = armature
    p[at.damping] = damping
    p[at.coulomb] = coulomb
    p[at.coulomb_velocity] = coulomb_velocity
    p[at.payload_mass] = payload_mass
    p[at.payload_position] = payload_position
    p[at.gravity] = (0.0, 0.0, -arm.gravity) if gravity is None else gravity
    return p


def file_parameter_vector(arm, **terms):
    """The parameter vector the arm file itself gives: its first inertial set, its armature and friction (the
    plant FMU's start values); `terms` as parameter_vector's (gravity=...) change the others."""
    return parameter_vector(arm, armature=arm.armature, damping=arm.damping, coulomb=arm.coulomb, **terms)


def link_values(arm, inertial_set):
    """{parameter name: value} of an inertial set's link parameters (masses, centres of mass, inertias):
    what naming the set in a scenario sets. ValueError for an unknown set."""
    p, at = parameter_vector(arm, inertial_set), layout(arm)
    return {q.name: float(p[at.index[q.name]]) for q in at.link_parameters}
