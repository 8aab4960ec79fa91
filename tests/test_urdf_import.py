"""`ilc-fmi arm import`: public URDFs imported as arm files give Pinocchio's dynamics of the same URDF; what the
import refuses is refused in one line naming the joint or the link."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from urdf_arm_model import dynamics, model_from_arm, read_arm, reference_model, reference_q, robots_folder

from ilc_fmi import cli
from ilc_fmi.arm.urdf import UrdfError, arm_toml, read_chain

HERE = Path(__file__).parent / "urdf"
TOLERANCE = 1e-9


# (URDF under robots/, --base, --tip, movable joints)
PUBLIC = [
    ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8", 7),
    ("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand", 7),
    ("ur_description/urdf/ur5_robot.urdf", None, None, 6),
    ("ur_description/urdf/ur5_robot.urdf", None, "tool0", 6),
    ("xarm_description/urdf/xarm7.urdf", None, None, 7),
    ("z1_description/urdf/z1.urdf", None, None, 7),
    ("z1_description/urdf/z1.urdf", None, "link06", 6),
    ("kinova_description/robots/kinova.urdf", None, None, 6),
    ("double_pendulum_description/urdf/double_pendulum_continuous.urdf", None, None, 2),
    ("so_arm_description/urdf/so100.urdf", None, None, 6),
    ("so_arm_description/urdf/so101.urdf", None, None, 6),  # point masses on fixed links
    ("talos_data/robots/talos_left_arm.urdf", None, None, 7),  # a point mass on the force sensor's link
]


def imported(tmp_path, urdf, base=None, tip=None, name="arm"):
    chain = read_chain(urdf, base, tip)
    path = tmp_path / f"{name}.toml"
    path.write_text(arm_toml(chain, name), encoding="utf-8")
    return chain, read_arm(path)


@pytest.mark.parametrize("relative, base, tip, count", PUBLIC,
                         ids=[f"{Path(r).stem}-{t or 'default'}" for r, _, t, _ in PUBLIC])
def test_imported_arm_has_pinocchios_dynamics_of_the_urdf(tmp_path, relative, base, tip, count):
    urdf = robots_folder() / relative
    chain, arm = imported(tmp_path, urdf, base, tip)
    names = [joint["name"] for joint in arm["joints"]]
    assert len(names) == count
    ours = model_from_arm(arm)
    theirs = reference_model(urdf, names, chain.base)
    continuous = [theirs.joints[i].nq == 2 for i in range(1, theirs.njoints)]
    assert continuous == [joint.get("continuous", False) for joint in arm["joints"]]

    rng = np.random.default_rng(23)
    worst = dict.fromkeys(("M", "RNEA", "G", "C", "ABA"), 0.0)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, count)
        v, a, tau = (rng.normal(0.0, 2.0, count) for _ in range(3))
        mine = dynamics(ours, q, v, a, tau)
        reference = dynamics(theirs, reference_q(theirs, q), v, a, tau)
        for key, value in mine.items():
            worst[key] = max(worst[key], float(np.abs(value - reference[key]).max()))
    print(f"{relative} tip {chain.tip}: largest differences " + ", ".join(f"{k} {e:.1e}" for k, e in worst.items()))
    assert max(worst.values()) < TOLERANCE, worst


@pytest.mark.parametrize("relative, base, tip, count", PUBLIC[:4],
                         ids=[f"{Path(r).stem}-{t or 'default'}" for r, _, t, _ in PUBLIC[:4]])
def test_tool_point_is_the_tip_links_origin(tmp_path, relative, base, tip, count):
    import pinocchio as pin

    urdf = robots_folder() / relative
    chain, arm = imported(tmp_path, urdf, base, tip)
    ours = model_from_arm(arm)
    theirs = reference_model(urdf, [joint["name"] for joint in arm["joints"]], chain.base)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, count)
        data = ours.createData()
        pin.forwardKinematics(ours, data, q)
        tool = data.oMi[count].act(np.array(arm["tool"]["xyz"]))
        reference = theirs.createData()
        pin.framesForwardKinematics(theirs, reference, reference_q(theirs, q))
        base_frame = reference.oMf[theirs.getFrameId(chain.base)]
        expected = base_frame.actInv(reference.oMf[theirs.getFrameId(chain.tip)].translation)
        assert np.abs(tool - expected).max() < 1e-12


def test_limits_and_drive_come_from_the_urdf(tmp_path):
    _, arm = imported(tmp_path, robots_folder() / "xarm_description/urdf/xarm7.urdf")
    joint2 = arm["joints"][1]  # <limit effort="50" lower="-2.059" upper="2.0944" velocity="3.14"/>
    assert joint2["q_min_deg"] == pytest.approx(math.degrees(-2.059), abs=5e-10)  # rounded to 1e-9 deg
    assert joint2["q_max_deg"] == pytest.approx(math.degrees(2.0944), abs=5e-10)  # rounded to 1e-9 deg
    assert joint2["qd_max_deg_s"] == pytest.approx(math.degrees(3.14), abs=5e-10)  # rounded to 1e-9 deg
    assert (joint2["tau_max"], joint2["damping"], joint2["coulomb"], joint2["armature"]) == (50.0, 10.0, 1.0, 0.0)
    assert arm["inertial_sets"]["urdf"]["source"].startswith("xarm7.urdf (robot UF_ROBOT): <inertial> of each link")
    _, pendulum = imported(tmp_path, robots_folder() / "double_pendulum_description/urdf/"
                           "double_pendulum_continuous.urdf")
    for joint in pendulum["joints"]:  # continuous, and its <limit> states 0 for velocity and effort
        assert joint["continuous"] is True
        assert not {"q_min_deg", "q_max_deg", "qd_max_deg_s", "tau_max"} & set(joint)


def test_a_chain_of_12_joints_is_imported_and_13_are_refused(tmp_path):
    def chain(count):  # rpy in the joints' and the inertials' origins, unit-less axes
        links = "".join(f'<link name="l{i}"><inertial><origin xyz="0.01 0.02 0.05" rpy="0.3 -0.2 0.1"/>'
                        '<mass value="1"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0.001" ixz="0" iyz="0"/>'
                        '</inertial></link>' for i in range(1, count + 1))
        joints = "".join(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                         f'<origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="1 1 0"/>'
                         f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>' for i in range(1, count + 1))
        path = tmp_path / f"chain{count}.urdf"
        path.write_text(f'<robot name="chain"><link name="l0"/>{links}{joints}</robot>', encoding="utf-8")
        return path

    twelve = chain(12)
    _, arm = imported(tmp_path, twelve)
    assert len(arm["joints"]) == 12
    assert arm["joints"][0]["axis"] == pytest.approx([math.sqrt(0.5), math.sqrt(0.5), 0.0], abs=1e-15)
    theirs = reference_model(twelve, [j["name"] for j in arm["joints"]], "l0")
    q, v, a, tau = (np.linspace(-1.0, 1.0, 12) * k for k in (1.0, 2.0, 3.0, 4.0))
    mine, reference = dynamics(model_from_arm(arm), q, v, a, tau), dynamics(theirs, q, v, a, tau)
    assert all(np.abs(mine[key] - reference[key]).max() < TOLERANCE for key in mine)
    with pytest.raises(UrdfError, match=r"chain13\.urdf: 13 movable joints between l0 and l13: at most 12"):
        read_chain(chain(13))


@pytest.mark.parametrize("file, tip, message", [
    ("mimic.urdf", None, r"mimic\.urdf: joint elbow \(revolute\) mimics joint shoulder"),
    ("prismatic.urdf", None, r"prismatic\.urdf: joint slider is prismatic: only revolute and continuous"),
    ("floating.urdf", None, r"floating\.urdf: joint free is floating: only revolute and continuous"),
    ("branch.urdf", None, r"branch\.urdf: the chain branches at link torso \(to left, right\): choose the tip "
                          r"link with --tip"),
    ("bad_inertia.urdf", None, r"bad_inertia\.urdf: link lower <inertial>: inertia not positive semi-definite"),
    ("massless.urdf", None, r"massless\.urdf: joint elbow: the joint-space mass matrix is singular at q = "
                            r"\(.*\) deg: no mass moves with this joint \(links without mass: lower\)"),
    ("point_mass.urdf", None, r"point_mass\.urdf: link lower \(moved by joint elbow\) and the links fixed to it: "
                              r"inertia not positive definite \(smallest principal moment 0 kg\.m2\)"),
    ("revolute_without_range.urdf", None, r"revolute_without_range\.urdf: joint shoulder \(revolute\): <limit> "
                                          r"lower = upper = 0, no range"),
    ("branch.urdf", "nowhere", r"branch\.urdf: no link nowhere \(--tip\)"),
])
def test_refusals_name_the_joint_or_link(file, tip, message):
    with pytest.raises(UrdfError, match=message) as caught:
        read_chain(HERE / file, tip=tip)
    assert "\n" not in str(caught.value)


def test_a_point_mass_is_folded_into_a_body(tmp_path):
    chain, arm = imported(tmp_path, HERE / "point_mass.urdf", tip="upper")  # elbow locked, lower on upper
    assert (chain.folded, chain.locked) == (["sensor_mount"], [("elbow", "revolute")])
    upper = arm["inertial_sets"]["urdf"]["links"][0]
    assert upper["mass"] == 3.0
    assert upper["com"] == pytest.approx([0.0, 0.0, (0.1 + 0.05 + 0.2) / 3], abs=1e-15)


def test_a_branch_is_imported_once_the_tip_is_chosen(tmp_path):
    chain, arm = imported(tmp_path, HERE / "branch.urdf", tip="right")
    assert [j["name"] for j in arm["joints"]] == ["waist", "right_shoulder"]
    assert chain.locked == [("left_shoulder", "revolute")]  # the other arm, locked at 0, its mass on the torso
    assert arm["inertial_sets"]["urdf"]["links"][0]["mass"] == 2.0


@pytest.mark.parametrize("text, message", [
    (None, "no such file"),
    ("robot", "not XML"),
    ("<robots/>", r"no <robot>: the document's element is <robots>"),
    ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY e SYSTEM "file:///etc/passwd">]><robot name="r">&e;</robot>',
     r"has a <!DOCTYPE>"),
    ('<robot><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
     '<child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/><axis xyz="0 0 x"/></joint></robot>',
     r"joint j <axis>: xyz=\"0 0 x\" is not 3 finite numbers"),
    ('<robot><link name="a"/><link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" '
     'ixz="0" iyz="0"/></inertial></link><joint name="table" type="planar"><parent link="a"/><child link="b"/>'
     '</joint></robot>', r"joint table is planar: only revolute and continuous joints are imported"),
    ('<robot><link name="a"/><link name="b"><inertial><mass value="-1"/></inertial></link>'
     '<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>',
     r"link b <inertial>: mass -1 kg <= 0"),
    ('<robot><link name="a"/><link name="b"><inertial><origin xyz="50 0 0"/><mass value="6000"/>'
     '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link><link name="c"><inertial>'
     '<origin xyz="-50 0 0"/><mass value="6000"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>'
     '</inertial></link><joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint>'
     '<joint name="f" type="fixed"><parent link="b"/><child link="c"/></joint></robot>',
     r"link b \(moved by joint j\) and the links fixed to it: mass together beyond 10000 kg"),
    ('<robot><link name="a"/><link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3" ixy="0" '
     'ixz="0" iyz="0"/></inertial></link><joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
     '</joint></robot>', r"link b \(moved by joint j\) and the links fixed to it: principal moments 1, 1, 3 kg\.m2 "
     r"break the triangle inequality"),
])
def test_bad_files_are_refused_in_one_line_naming_the_file(tmp_path, text, message):
    path = tmp_path / "robot.urdf"
    if text is not None:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(UrdfError, match=f"^{re.escape(str(path))}: {message}"):
        read_chain(path)


def test_cli_writes_the_arm_file_and_refuses_to_replace_it(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    urdf = str(HERE / "branch.urdf")
    assert cli.main(["arm", "import", urdf, "--name", "two", "--tip", "left"]) == 0
    written = read_arm(tmp_path / "two.toml")
    assert (written["name"], written["convention"], len(written["joints"])) == ("two", "urdf", 2)
    before = (tmp_path / "two.toml").read_bytes()
    capsys.readouterr()
    assert cli.main(["arm", "import", urdf, "--name", "two", "--tip", "right"]) == 1
    assert capsys.readouterr().err == "ilc-fmi: error: two.toml: exists; --force replaces it\n"
    assert (tmp_path / "two.toml").read_bytes() == before
    assert cli.main(["arm", "import", urdf, "--name", "two", "--tip", "right", "--force"]) == 0
    assert read_arm(tmp_path / "two.toml")["joints"][1]["name"] == "right_shoulder"
    assert [p.name for p in tmp_path.iterdir()] == ["two.toml"]  # no temporary file left
    capsys.readouterr()
    assert cli.main(["arm", "import", urdf, "--name", "out", "--out", str(tmp_path / "out.toml")]) == 1
    assert capsys.readouterr().err == f"ilc-fmi: error: {urdf}: the chain branches at link torso (to left, right): " \
        "choose the tip link with --tip\n"
    assert not (tmp_path / "out.toml").exists()
    assert cli.main(["arm", "import", urdf, "--name", "Two"]) == 1
    assert capsys.readouterr().err == "ilc-fmi: error: --name Two: use lower-case letters, digits and _ only\n"
    assert cli.main(["arm", "import", urdf, "--name", "two", "--out", "other.toml", "--tip", "left"]) == 1
    assert capsys.readouterr().err == "ilc-fmi: error: other.toml: an arm file is named after its arm: two.toml\n"


def test_names_with_any_character_stay_valid_toml(tmp_path):
    name = 'shoulder "one" \\ # \x7f é'
    path = tmp_path / "names.urdf"
    path.write_text('<robot name="r&quot;#"><link name="base"/><link name="arm # [x]&#10;y"><inertial><mass value="1"/>'
                    '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
                    f'<joint name="{name.replace(chr(34), "&quot;")}" type="continuous"><parent link="base"/>'
                    '<child link="arm # [x]&#10;y"/></joint></robot>', encoding="utf-8")
    _, arm = imported(tmp_path, path)
    assert arm["joints"][0]["name"] == name
    assert arm["inertial_sets"]["urdf"]["source"].startswith('names.urdf (robot r"#): ')


def test_a_name_that_would_end_its_string_adds_no_table(tmp_path):
    # a joint name and a robot name that, pasted unquoted, would end their string and add a [controller] law
    text = '"\n[controller]\nlaw = "venv.__main__:X"\nswallow = """'
    xml = text.replace('"', "&quot;").replace("\n", "&#10;")
    path = tmp_path / "inject.urdf"
    path.write_text(f'<robot name="{xml}"><link name="base"/><link name="arm"><inertial><mass value="1"/>'
                    '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
                    f'<joint name="{xml}" type="continuous"><parent link="base"/><child link="arm"/></joint></robot>',
                    encoding="utf-8")
    _, arm = imported(tmp_path, path)
    assert arm["joints"][0]["name"] == text and arm["title"] == f"{text}, imported from inject.urdf"
    assert set(arm) == {"name", "title", "convention", "gravity", "sources", "tool", "joints", "inertial_sets"}


def test_cli_says_which_limits_the_urdf_does_not_state(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "wheel.urdf").write_text(
        '<robot><link name="a"/><link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" '
        'ixz="0" iyz="0"/></inertial></link><joint name="spin" type="continuous"><parent link="a"/><child link="b"/>'
        '<limit effort="3"/></joint></robot>', encoding="utf-8")
    assert cli.main(["arm", "import", "wheel.urdf", "--name", "wheel"]) == 0
    assert "ilc-fmi: warning: wheel.urdf: no velocity limit for joint spin (0 or absent): fill in qd_max_deg_s in " \
        "wheel.toml before use\n" in capsys.readouterr().err
    joint = read_arm(tmp_path / "wheel.toml")["joints"][0]
    assert (joint["tau_max"], "qd_max_deg_s" in joint) == (3.0, False)


@pytest.mark.parametrize("relative, base, tip, count", PUBLIC,
                         ids=[f"{Path(r).stem}-{t or 'default'}" for r, _, t, _ in PUBLIC])
def test_the_arm_reader_loads_imported_files_with_pinocchios_dynamics(tmp_path, relative, base, tip, count):
    from ilc_fmi.arm import ArmError, load_arm
    from ilc_fmi.arm.dynamics import dynamics_functions
    from ilc_fmi.arm.parameters import parameter_vector

    urdf = robots_folder() / relative
    chain = read_chain(urdf, base, tip)
    path = tmp_path / "arm.toml"
    text = arm_toml(chain, "arm")
    path.write_text(text, encoding="utf-8")
    if any(j.velocity is None or j.effort is None for j in chain.joints):  # the double pendulum states none
        with pytest.raises(ArmError, match=r"joints\[1\]\.(qd_max_deg_s|tau_max): missing"):
            load_arm(path)
        text = text.replace("# qd_max_deg_s = ?", "qd_max_deg_s = 360.0").replace("# tau_max = ?", "tau_max = 1.0")
        path.write_text(text, encoding="utf-8")
    arm = load_arm(path)
    assert arm.n == count
    functions, p = dynamics_functions(arm), parameter_vector(arm)
    theirs = reference_model(urdf, [joint.name for joint in chain.joints], chain.base)
    rng = np.random.default_rng(11)
    worst = dict.fromkeys(("M", "RNEA", "G", "C", "FD"), 0.0)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, count)
        v, a, tau = (rng.normal(0.0, 2.0, count) for _ in range(3))
        reference = dynamics(theirs, reference_q(theirs, q), v, a, tau)
        mine = {"M": np.array(functions["crba"](q, p)), "RNEA": functions["rnea"](q, v, a, p).full().ravel(),
                "G": functions["generalized_gravity"](q, p).full().ravel(),
                "C": np.array(functions["coriolis_matrix"](q, v, p)),
                "FD": functions["forward_dynamics"](q, v, tau, p).full().ravel()}
        reference["FD"] = reference["ABA"]
        for key, value in mine.items():
            worst[key] = max(worst[key], float(np.abs(value - reference[key]).max()))
    print(f"{relative} tip {chain.tip}, the reader's CasADi model: largest differences "
          + ", ".join(f"{k} {e:.1e}" for k, e in worst.items()))
    assert max(worst.values()) < TOLERANCE, worst


def test_a_massless_link_is_imported_where_the_mass_matrix_stays_positive_definite(tmp_path):
    from ilc_fmi.arm import ArmError, load_arm

    chain, arm = imported(tmp_path, HERE / "massless_middle.urdf")  # elbow's link has no mass, but it carries the hand
    assert arm["inertial_sets"]["urdf"]["links"][1]["mass"] == 0.0
    loaded = load_arm(tmp_path / "arm.toml")  # the arm reader accepts it too, and its mass matrix is definite
    assert loaded.inertial_sets["urdf"][1].mass == 0.0
    # the same link at the tip moves nothing: refused by the arm reader as by the import, naming the joint
    text = (tmp_path / "arm.toml").read_text()
    links = text[text.index("links = ["):]
    lifeless = text.replace(links, links.replace("mass = 1.0", "mass = 0.0", 2).replace(
        "inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]", "inertia = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"))
    (tmp_path / "lifeless.toml").write_text(lifeless)
    with pytest.raises(ArmError, match=r"lifeless\.toml: inertial_sets\.urdf: the joint-space mass matrix is "
                                              r"singular at q = \(.*\) deg: nothing with mass or inertia moves with "
                                              r"joint \d \((shoulder|elbow|wrist)\)$"):
        load_arm(tmp_path / "lifeless.toml")


def test_a_mistyped_tip_or_base_gets_a_suggestion():
    baxter = robots_folder() / "baxter_description/urdf/baxter.urdf"
    with pytest.raises(UrdfError, match=r"baxter\.urdf: no link right_hand \(--tip\); did you mean right_hand_link"):
        read_chain(baxter, tip="right_hand")
    with pytest.raises(UrdfError, match=r"no link torsoo \(--base\); did you mean torso"):
        read_chain(baxter, base="torsoo", tip="right_hand_link")


@pytest.mark.parametrize("relative", ["ur_description/urdf/ur3_robot.urdf", "xarm_description/urdf/xarm7.urdf"])
def test_limits_are_rounded_and_home_is_inside_them_off_singularities(tmp_path, relative):
    from ilc_fmi.arm import load_arm
    from ilc_fmi.arm.posture import choose_home, manipulability, tool_jacobian
    from ilc_fmi.task.arm_view import arm_view

    chain, raw = imported(tmp_path, robots_folder() / relative)
    text = (tmp_path / "arm.toml").read_text()
    degrees = re.findall(r"^(?:q_min_deg|q_max_deg|qd_max_deg_s) = (\S+)$", text, re.M)
    assert degrees and all(len(v.partition(".")[2]) <= 9 for v in degrees), degrees
    assert "-360.0000000000237" not in text
    arm = load_arm(tmp_path / "arm.toml")
    span = np.minimum(arm.q_max, np.pi) - np.maximum(arm.q_min, -np.pi)
    assert np.all(arm.home - np.maximum(arm.q_min, -np.pi) >= span / 4 - 1e-6)
    assert np.all(np.minimum(arm.q_max, np.pi) - arm.home >= span / 4 - 1e-6)
    # off every singularity, where all zeros is singular (the UR3 stretched out, its wrist straight)
    sigma = lambda q: np.linalg.svd(tool_jacobian(arm.joints, arm.tool, q), compute_uv=False)  # noqa: E731
    assert sigma(np.zeros(arm.n)).min() < 1e-12 and sigma(arm.home).min() > 0.02
    assert manipulability(tool_jacobian(arm.joints, arm.tool, arm.home)) > \
        manipulability(tool_jacobian(arm.joints, arm.tool, np.zeros(arm.n)))
    # `scenario new` applies the same rule on the arm's CasADi Jacobian and finds the same posture
    view = arm_view(tmp_path / "arm.toml")
    ruled = choose_home(lambda q: np.array(view.tool_jacobian(q)), arm.q_min, arm.q_max)
    assert np.degrees(ruled) == pytest.approx(np.degrees(arm.home), abs=1e-6)


def test_home_is_taken_from_the_command_line_and_checked(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    urdf = str(robots_folder() / "ur_description/urdf/ur3_robot.urdf")
    assert cli.main(["arm", "import", urdf, "--name", "ur3", "--home", "10,-80,70,-80,-90,5"]) == 0
    assert re.findall(r"^home_deg = (\S+)$", Path("ur3.toml").read_text(), re.M) == \
        ["10.0", "-80.0", "70.0", "-80.0", "-90.0", "5.0"]
    assert cli.main(["arm", "import", urdf, "--name", "ur3", "--home", "10,-80", "--force"]) == 1
    assert cli.main(["arm", "import", urdf, "--name", "ur3", "--home", "10,-80,70,-80,-90,x", "--force"]) == 1
    assert cli.main(["arm", "import", urdf, "--name", "ur3", "--home", "400,-80,70,-80,-90,5", "--force"]) == 1
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert errors[0].endswith("--home: 2 angle(s) for the 6 joints from link world to link wrist_3_link")
    assert errors[1].endswith("--home 10,-80,70,-80,-90,x: give one angle in degrees per joint, separated by commas")
    assert re.search(r"--home: joint shoulder_pan_joint at 400 deg is outside its limits \[-360, 360\] deg$",
                     errors[2])
    assert len(errors) == 3
