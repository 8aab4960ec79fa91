"""Arm description files: the model each one gives against Pinocchio (built from the file's own numbers), the
checks of the reader, and the iiwa's parameters kept as they were."""

from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

import numpy as np
import pinocchio as pin
import pytest
from pinocchio_reference import aba, build_model, random_states, rnea, tool_point
from shipped_arms import SHIPPED

from ilc_fmi.arm import ArmError, load_arm
from ilc_fmi.arm.dynamics import dynamics_functions
from ilc_fmi.arm.kinematics import kinematics_functions
from ilc_fmi.arm.parameters import layout, parameter_vector

TEST_ARMS = Path(__file__).with_name("arms")
ARMS = {**{name: name for name in SHIPPED}, "two_link": TEST_ARMS / "two_link.toml",
        "chain12": TEST_ARMS / "chain12.toml"}  # chain12: continuous joints, 12 of them


def _loaded_parameters(arm):
    """The arm's default set with armature, friction, a payload and a tilted gravity: every term of p used."""
    n = arm.n
    return parameter_vector(arm, armature=np.linspace(0.1, 0.5, n), damping=np.linspace(0.2, 0.6, n),
                            coulomb=np.linspace(0.3, 0.1, n), coulomb_velocity=0.05, payload_mass=1.5,
                            payload_position=(0.01, -0.02, 0.03), gravity=(0.3, -0.2, -9.8))


@pytest.mark.parametrize("name", ARMS)
def test_kinematics_and_dynamics_equal_pinocchio(name):
    """The tool point, M, C, G, RNEA and FD of our CasADi model against Pinocchio's algorithms on a model built
    from the file's own numbers, for every inertial set, bare and with every term of p in use."""
    arm = load_arm(ARMS[name])
    functions = dynamics_functions(arm)
    pose, _ = kinematics_functions(arm)
    worst = dict.fromkeys(("tool", "M", "C", "G", "RNEA", "FD"), 0.0)

    def compare(key, ours, theirs, scale=1.0):
        difference = float(np.abs(np.asarray(ours, dtype=float) - theirs).max())
        worst[key] = max(worst[key], difference)
        assert difference <= 1e-9 * scale, (key, difference)

    sets = [parameter_vector(arm, name) for name in arm.inertial_sets] + [_loaded_parameters(arm)]
    for p in sets:
        model = build_model(p, arm)
        data = model.createData()
        for q, qd, qdd in zip(*random_states(10, seed=7, arm=arm)):
            compare("tool", pose(q)[0].full().ravel(), tool_point(model, q, arm))
            tau = rnea(model, p, q, qd, qdd, arm)
            compare("RNEA", functions["rnea"](q, qd, qdd, p).full().ravel(), tau)
            M = pin.crba(model, data, q)
            compare("M", functions["crba"](q, p), np.triu(M) + np.triu(M, 1).T)
            compare("G", functions["generalized_gravity"](q, p).full().ravel(),
                    pin.computeGeneralizedGravity(model, data, q))
            compare("C", functions["coriolis_matrix"](q, qd, p), pin.computeCoriolisMatrix(model, data, q, qd))
            compare("FD", functions["forward_dynamics"](q, qd, tau, p).full().ravel(), aba(model, p, q, qd, tau, arm),
                    scale=max(1.0, np.abs(qdd).max()))
    print(f"{name}: largest differences to Pinocchio " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))


@pytest.mark.parametrize("name", ARMS)
def test_the_parameters_are_the_files_numbers(name):
    """Every inertial parameter is the number the file writes, in the file's own frame (standard DH: at the
    link's far end), not one moved into an internal frame: the dynamics move them, as Pinocchio does above."""
    arm = load_arm(ARMS[name])
    at = layout(arm)
    raw = tomllib.loads(arm.data.decode())
    for name, entry in raw["inertial_sets"].items():
        p = parameter_vector(arm, name)
        for i, link in enumerate(entry["links"]):
            assert p[at.mass][i] == link["mass"]
            assert [p[at.com_x][i], p[at.com_y][i], p[at.com_z][i]] == link["com"]
            assert [p[block][i] for block in at.inertia] == link["inertia"]


def test_the_iiwa_parameter_vector_keeps_its_names_and_order():
    """The FMU parameters of the paper's arm as they have always been: ten link blocks, three joint blocks, then
    the scalars, each element i of a block for joint or link i."""
    arm = load_arm("iiwa14")
    names = [p.name for p in layout(arm).parameters]
    stems = ["mass", "com_x", "com_y", "com_z", "I_xx", "I_yy", "I_zz", "I_xy", "I_xz", "I_yz",
             "armature", "damping", "coulomb"]
    expected = [f"{stem}[{i}]" for stem in stems for i in range(1, 8)] + [
        "coulomb_velocity", "payload_mass", "payload_x", "payload_y", "payload_z", "gravity_x", "gravity_y",
        "gravity_z", "base_alpha_x", "base_alpha_y"]
    assert names == expected
    p = parameter_vector(arm, "drake")
    at = layout(arm)
    assert p[at.mass].tolist() == [link.mass for link in arm.inertial_sets["drake"]]
    assert p[at.gravity].tolist() == [0.0, 0.0, -9.81] and p[at.coulomb_velocity] == 0.02


def test_the_iiwa_plant_variables_keep_their_value_references():
    from ilc_fmi.fmu.plant.variables import model_variables

    arm = load_arm("iiwa14")
    vr = {v.name: v.vr for v in model_variables(arm)}
    for i in range(1, 8):
        assert (vr[f"q[{i}]"], vr[f"qd[{i}]"], vr[f"tau[{i}]"], vr[f"q0[{i}]"], vr[f"q_offset[{i}]"]) == \
            (i, 10 + i, 40 + i, 60 + i, 400 + i)
    assert [vr[p.name] for p in layout(arm).parameters] == list(range(100, 201))
    assert (vr["n_substeps"], vr["tau_saturation"], vr["friction_variation"]) == (201, 301, 415)


def test_twelve_joints_get_value_references_that_do_not_collide():
    from ilc_fmi.fmu.plant.variables import model_variables

    arm = load_arm(ARMS["chain12"])
    variables = model_variables(arm)
    by_type = {}
    for v in variables:
        by_type.setdefault(v.type, []).append(v.vr)
    assert all(len(vrs) == len(set(vrs)) for vrs in by_type.values())
    assert sum(v.name.startswith("q[") for v in variables) == 12


GOOD = (TEST_ARMS / "two_link.toml").read_text()


@pytest.mark.parametrize("change, field", [
    (("mass = 3.0", "mass = -3.0"), "inertial_sets.nominal.links[1].mass"),
    (("inertia = [0.0", "inertia = [-0.5"), "inertial_sets.nominal.links[1].inertia"),
    (("q_max_deg = 150.0", "q_max_deg = -170.0"), "joints[1].q_max_deg"),
    (('convention = "standard-dh"', 'convention = "dh"'), "convention"),
    (('name = "two_link"', 'name = "other"'), "name"),
    (("qd_max_deg_s = 120.0", "qd_max_deg_s = 0.0"), "joints[1].qd_max_deg_s"),
])
def test_a_bad_file_is_one_line_naming_the_file_and_the_field(tmp_path, change, field):
    path = tmp_path / "two_link.toml"
    path.write_text(GOOD.replace(*change, 1))
    with pytest.raises(ArmError) as raised:
        load_arm(path)
    message = str(raised.value)
    assert "\n" not in message and message.startswith(f"{path}: {field}:")


def test_the_inertia_must_satisfy_the_triangle_inequality(tmp_path):
    text = GOOD.split("[inertial_sets.nominal]")[0] + """[inertial_sets.nominal]
source = "bad"
frame = "standard DH"
links = [
  { mass = 1.0, com = [0.0, 0.0, 0.0], inertia = [0.01, 0.01, 0.05, 0.0, 0.0, 0.0] },
  { mass = 1.0, com = [0.0, 0.0, 0.0], inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] },
]
"""
    path = tmp_path / "two_link.toml"
    path.write_text(text)
    with pytest.raises(ArmError, match=r"inertial_sets\.nominal\.links\[1\]\.inertia: breaks the triangle"):
        load_arm(path)


def _massless(links, armature="0.05"):
    head = GOOD.split("[inertial_sets.nominal]")[0].replace("armature = 0.05", f"armature = {armature}")
    return head + f"""[inertial_sets.nominal]
source = "massless links"
frame = "standard DH"
links = [
  {links[0]},
  {links[1]},
]
"""


def test_a_link_without_mass_is_accepted_where_the_mass_matrix_stays_positive_definite(tmp_path):
    from ilc_fmi.arm.description import internal_bodies
    from ilc_fmi.arm.posture import mass_matrix

    path = tmp_path / "two_link.toml"
    # link 1 as the Robotics Toolbox's Puma 560 link 1: mass 0, a lumped inertia about one axis (no rigid body)
    lumped = "{ mass = 0.0, com = [0.0, 0.0, 0.0], inertia = [0.0, 0.35, 0.0, 0.0, 0.0, 0.0] }"
    body = "{ mass = 1.5, com = [-0.12, 0.0, 0.01], inertia = [0.005, 0.009, 0.011, 0.0, 0.0, 0.0] }"
    path.write_text(_massless([lumped, body]))
    arm = load_arm(path)
    p = parameter_vector(arm, armature=arm.armature)
    crba = dynamics_functions(arm)["crba"]
    links = internal_bodies(arm.inertial_sets["nominal"], arm.inertial_frames)  # standard DH: the joints' frames
    for q in ([0.3, -0.7], [2.0, 1.1]):  # our CasADi model and the numpy one of the check agree
        M = np.array(crba(q, p))
        assert np.abs(M - mass_matrix(arm.joints, links, arm.armature, q)).max() < 1e-12
    # link 2 without mass and inertia: only its armature moves with joint 2
    nothing = "{ mass = 0.0, com = [0.0, 0.0, 0.0], inertia = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0] }"
    path.write_text(_massless([body, nothing]))
    assert load_arm(path).inertial_sets["nominal"][1].mass == 0.0
    path.write_text(_massless([body, nothing], armature="0.0"))
    with pytest.raises(ArmError, match=r"two_link\.toml: inertial_sets\.nominal: the joint-space mass matrix is "
                                       r"singular at q = \(20, 40\) deg: nothing with mass or inertia moves with "
                                       r"joint 2 \(j2\)$"):
        load_arm(path)
    negative = "{ mass = 0.0, com = [0.0, 0.0, 0.0], inertia = [0.1, 0.1, 0.1, 0.2, 0.0, 0.0] }"
    path.write_text(_massless([body, negative]))
    with pytest.raises(ArmError, match=r"links\[2\]\.inertia: must be positive semi-definite"):
        load_arm(path)


def test_joint_and_link_counts_are_checked(tmp_path):
    path = tmp_path / "two_link.toml"
    path.write_text(GOOD.replace("links = [\n", "links = [\n  { mass = 1.0, com = [0.0, 0.0, 0.0], "
                                 "inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0] },\n", 1))
    with pytest.raises(ArmError, match=r"links: needs one link per joint \(2\), has 3"):
        load_arm(path)
    joint = GOOD[GOOD.index("[[joints]]"):GOOD.index("[[joints]]", GOOD.index("[[joints]]") + 1)]
    path.write_text(GOOD.replace(joint, joint * 12, 1))
    with pytest.raises(ArmError, match=r"joints: needs 1 to 12 joints"):
        load_arm(path)


def test_the_same_content_gives_the_same_arm(tmp_path):
    copy = tmp_path / "two_link.toml"
    copy.write_text(GOOD)
    assert load_arm(copy) is load_arm(ARMS["two_link"])
