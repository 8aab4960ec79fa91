"""`ilc-fmi scenario new`: the ellipse placed and solved for an arm, the PD rule, and a scenario that learns.

The arms: today's iiwa 14 and two synthetic 3-joint arms built here with CasADi from modified-DH rows, their
dynamics by Lagrange's equations (not the project's RNEA): one planar in the horizontal plane (the tool point
has a redundant joint in the plane), one with a vertical yaw joint and two pitch joints (gravity loads it).
"""

import json
import re
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from ilc_fmi import cli
from ilc_fmi.files.toml_file import parse_toml
from ilc_fmi.new_scenario import COMMUNICATION_DELAY, scenario_text
from ilc_fmi.task import ellipse_task as E
from ilc_fmi.task.arm_view import ArmView, arm_view
from ilc_fmi.task.gains import coupling_scale, joint_inertia, pd_gains
from ilc_fmi.task.reference import Ellipse


def _rot_x(angle):
    c, s = np.cos(angle), np.sin(angle)
    return ca.DM([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(angle):
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def synthetic_arm(name, rows, tool, masses, home_deg, *, limit_deg=150.0, qd_max=1.5, tau_max=60.0,
                  armature=0.05, gravity=9.81):
    """An arm of revolute joints from modified-DH rows (a, alpha_deg, d); link i a point mass at frame i + 1's
    origin (the last at the tool point); p = the link masses."""
    n = len(rows)
    q, qd, qdd, p = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd", "p"))
    rotation, origin, axes, origins = ca.DM.eye(3), ca.DM.zeros(3), [], []
    for i, (a, alpha_deg, d) in enumerate(rows):
        fixed = _rot_x(np.radians(alpha_deg))
        origin = origin + rotation @ (fixed @ ca.DM([a, 0.0, d]))
        rotation = rotation @ fixed @ _rot_z(q[i])
        axes.append(rotation[:, 2])
        origins.append(origin)
    tool_point = origins[-1] + rotation @ ca.DM(tool)
    points = origins[1:] + [tool_point]
    jacobian = ca.vertcat(ca.jacobian(tool_point, q), ca.horzcat(*axes))
    kinetic = sum(0.5 * p[i] * ca.sumsqr(ca.jacobian(points[i], q) @ qd) for i in range(n)) \
        + 0.5 * armature * ca.sumsqr(qd)
    potential = sum(p[i] * gravity * points[i][2] for i in range(n))
    M = ca.hessian(kinetic, qd)[0]
    tau = M @ qdd + ca.jacobian(M @ qd, q) @ qd - ca.gradient(kinetic, q) + ca.gradient(potential, q)
    ones = np.ones(n)
    return ArmView(
        name=name, n=n, tool_pose=ca.Function("tool_pose", [q], [tool_point, rotation]),
        tool_jacobian=ca.Function("tool_jacobian", [q], [jacobian]),
        crba=ca.Function("crba", [q, p], [ca.substitute(M, qd, ca.DM.zeros(n))]),
        rnea=ca.Function("rnea", [q, qd, qdd, p], [tau]), p=np.array(masses, dtype=float), inertial_set="points",
        mass=np.array(masses, dtype=float), inertia=np.zeros((n, 6)), armature=armature * ones,
        damping=np.zeros(n), coulomb=np.zeros(n), home=np.radians(home_deg), q_min=-np.radians(limit_deg) * ones,
        q_max=np.radians(limit_deg) * ones, qd_max=qd_max * ones, tau_max=tau_max * ones)


def planar3(**changes):
    arm = synthetic_arm("planar3", [(0.0, 0.0, 0.3), (0.4, 0.0, 0.0), (0.3, 0.0, 0.0)], [0.2, 0.0, 0.0],
                        [3.0, 2.0, 1.0], [0.0, 60.0, -90.0])
    return replace(arm, **changes)


def yaw_pitch_pitch(**changes):
    arm = synthetic_arm("yaw_pitch_pitch", [(0.0, 0.0, 0.4), (0.0, -90.0, 0.0), (0.45, 0.0, 0.0)],
                        [0.4, 0.0, 0.0], [4.0, 3.0, 2.0], [0.0, -30.0, 70.0])
    return replace(arm, **changes)


ARMS = {"iiwa14": lambda: arm_view("iiwa14"), "planar3": planar3, "yaw_pitch_pitch": yaw_pitch_pitch}


@pytest.fixture(scope="module", params=sorted(ARMS))
def placed(request):
    arm = ARMS[request.param]()
    return arm, E.place_ellipse(arm)


def test_the_ellipse_is_tracked_within_the_limits_and_margins(placed):
    arm, placement = placed
    reference, task = placement.reference, placement.task
    assert len(reference) == 9665 and reference.time[-1] == pytest.approx(9.8)
    pose = arm.tool_pose.map(len(reference))
    points, rotations = (np.array(v) for v in pose(reference.q_d.T))
    path, home_rotation = E.tool_point_path(arm, task, reference.time)
    assert np.abs(points.T - path).max() < 1e-9
    # a horizontal lap through the home tool point, of the semi-axes chosen
    home_point = np.array(arm.tool_pose(arm.home)[0]).ravel()
    assert np.allclose(path[:, 2], home_point[2]) and np.allclose(path[0], home_point)
    radial = home_point[:2] / np.linalg.norm(home_point[:2])
    along, across = ((path[:, :2] - home_point[:2]) @ np.column_stack([radial, [-radial[1], radial[0]]])).T
    assert np.ptp(along) == pytest.approx(2 * task.semi_axis_x, rel=1e-6)
    assert np.ptp(across) == pytest.approx(2 * task.semi_axis_y, rel=1e-6)
    if arm.n >= 6:  # the 6-D task: the orientation stays the home posture's
        rotations = rotations.reshape(3, len(reference), 3).transpose(1, 0, 2)
        assert np.abs(rotations - np.array(home_rotation)).max() < 1e-9
    # joint limits with the margin, peak velocity and torque against the arm's ratings, computed here
    margin = np.radians(E.MARGIN_DEG)
    assert np.all(reference.q_d >= arm.q_min + margin) and np.all(reference.q_d <= arm.q_max - margin)
    qd = np.gradient(reference.q_d, reference.dt, axis=0)
    assert np.all(np.abs(qd).max(axis=0) <= E.VELOCITY_SHARE * arm.qd_max)
    qdd = np.gradient(qd, reference.dt, axis=0)
    tau = np.array([np.array(arm.rnea(q, v, a, arm.p)).ravel() for q, v, a in
                    zip(reference.q_d[::50], qd[::50], qdd[::50])])
    assert np.all(np.abs(tau).max(axis=0) <= E.TORQUE_SHARE * arm.tau_max)
    # the figures the scenario's comments quote are these
    assert placement.velocity_share == pytest.approx(np.abs(qd).max(axis=0) / arm.qd_max, rel=0.02, abs=1e-4)


def test_the_ellipse_shrinks_until_the_velocity_fits_then_refuses():
    arm = yaw_pitch_pitch()
    paper = Ellipse()
    paper_size = E.EllipseTask(tuple(np.degrees(arm.home)), paper.semi_axis_x, paper.semi_axis_y)
    coarse = E.task_reference(arm, paper_size, E.SEARCH_STRIDE)
    peak = np.abs(coarse.qd_d).max()  # the paper's size fits this arm
    assert E.limit_problem(arm, coarse) is None
    slow = replace(arm, qd_max=np.full(3, 0.7 * peak / E.VELOCITY_SHARE))  # fits a lap 0.7 times the size
    placement = E.place_ellipse(slow)
    assert placement.sizes_tried == 3
    assert placement.task.semi_axis_x == pytest.approx(paper.semi_axis_x * E.SHRINK**2)
    assert placement.task.semi_axis_y == pytest.approx(paper.semi_axis_y * E.SHRINK**2)
    assert placement.velocity_share.max() <= E.VELOCITY_SHARE
    # refused from home and from the home rule's posture, each reason said, then what to try
    with pytest.raises(E.PlacementError, match=r"^yaw_pitch_pitch: no ellipse fits from home, down to 9 x 5 mm: "
                                               r"joint \d needs \d+% of qd_max \(at most 50%\); nor from the home "
                                               r"rule's \(.*\) deg, down to 9 x 5 mm: joint \d needs \d+% of qd_max "
                                               r"\(at most 50%\); try a home_deg in the arm file"):
        E.place_ellipse(replace(arm, qd_max=np.full(3, 0.05 * peak)))
    with pytest.raises(E.PlacementError, match=r"^yaw_pitch_pitch: no ellipse fits from home, holding the posture "
                                               r"takes joint 2 \d+% of tau_max \(at most 70%\); nor"):
        E.place_ellipse(replace(arm, tau_max=np.full(3, 1.0)))


def _spectral_radius(J, b, Kp, Kd, dt, delay):
    """Largest |eigenvalue| of one joint J qdd + b qd = u under u[n] = -(Kp q + Kd qd)[n - delay], zero-order hold."""
    continuous = np.array([[0.0, 1.0, 0.0], [0.0, -b / J, 1.0 / J], [0.0, 0.0, 0.0]])
    step = expm(continuous * dt)
    A, B = step[:2, :2], step[:2, 2]
    size = 2 + delay  # q, qd and the torques computed but not yet applied, newest first
    loop = np.zeros((size, size))
    loop[:2, :2] = A
    loop[:2, -1] = B  # the oldest torque acts over this step
    loop[2, :2] = -np.array([Kp, Kd])
    for k in range(3, size):
        loop[k, k - 1] = 1.0
    return np.abs(np.linalg.eigvals(loop)).max()


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_pd_rule_gives_positive_gains_and_a_stable_delayed_loop(name):
    arm = ARMS[name]()
    dt, delay = 9.8 / 9664, 1 + COMMUNICATION_DELAY
    J = joint_inertia(arm)
    Kp, Kd, omega = pd_gains(J, dt, delay)
    assert np.all(Kp > 0) and np.all(Kd > 0) and omega > 0
    for j in range(arm.n):
        assert _spectral_radius(J[j], arm.damping[j], Kp[j], Kd[j], dt, delay) < 0.99
    # the rule's phase budget holds in the sampled loop: the 60 deg margin is used up (76.3 deg before delay) at
    # about 4.7 times the bandwidth, or at about 16 steps of delay instead of 3
    for scale, stable in ((4.0, True), (5.5, False)):
        assert (_spectral_radius(J[0], 0.0, scale**2 * Kp[0], scale * Kd[0], dt, delay) < 1.0) == stable
    for steps, stable in ((12, True), (20, False)):
        assert (_spectral_radius(J[0], 0.0, Kp[0], Kd[0], dt, steps) < 1.0) == stable


def _mimo_spectral_radius(M, Kp, Kd, dt, delay):
    """As _spectral_radius for the coupled arm M qdd = u at one posture, u = -(Kp q + Kd qd) delayed."""
    n = len(M)
    continuous = np.zeros((3 * n, 3 * n))
    continuous[:n, n:2 * n] = np.eye(n)
    continuous[n:2 * n, 2 * n:] = np.linalg.inv(M)
    step = expm(continuous * dt)
    size = (2 + delay) * n
    loop = np.zeros((size, size))
    loop[:2 * n, :2 * n] = step[:2 * n, :2 * n]
    loop[:2 * n, -n:] = step[:2 * n, 2 * n:]
    loop[2 * n:3 * n, :2 * n] = -np.hstack([np.diag(Kp), np.diag(Kd)])
    for k in range(1, delay):
        loop[(2 + k) * n:(3 + k) * n, (1 + k) * n:(2 + k) * n] = np.eye(n)
    return np.abs(np.linalg.eigvals(loop)).max()


def test_the_scenario_gains_keep_the_coupled_arm_stable_along_the_lap(placed):
    arm, placement = placed
    spec = parse_toml(scenario_text(arm, "mine", placement), "mine.toml", ValueError)
    Kp, Kd = np.array(spec["controller"]["Kp"]), np.array(spec["controller"]["Kd"])
    delay = 1 + spec["plant"]["input_delay"]
    for q in placement.reference.q_d[::200]:
        assert _mimo_spectral_radius(np.array(arm.crba(q, arm.p)), Kp, Kd, placement.reference.dt, delay) < 1.0


def test_the_scenario_text_states_its_numbers(placed):
    arm, placement = placed
    spec = parse_toml(scenario_text(arm, "mine", placement), "mine.toml", ValueError)
    assert spec["arm"] == arm.name and spec["name"] == "mine"
    assert spec["reference"]["semi_axis_x"] == placement.task.semi_axis_x
    assert spec["reference"]["start_posture_deg"] == pytest.approx(np.degrees(arm.home))
    controller, plant = spec["controller"], spec["plant"]
    assert controller["nominal.mass"] == pytest.approx(0.85 * arm.mass)
    assert controller["learning_shift"] == 2 + plant["input_delay"] and controller["q_filter_cutoff"] == 10.0
    D = joint_inertia(arm)
    s = coupling_scale(arm, placement.reference.q_d[::50], D)
    assert 0.0 < s <= 1.0
    Kp, Kd, _ = pd_gains(D, placement.reference.dt, 1 + plant["input_delay"], s)
    assert controller["Kp"] == pytest.approx(Kp, rel=1e-4) and controller["Kd"] == pytest.approx(Kd, rel=1e-4)
    assert controller["gamma"] in (1.0, 0.5, 0.25, 0.125)


def test_scenario_new_for_the_iiwa_learns(tmp_path, monkeypatch, capsys, full_build):
    monkeypatch.chdir(tmp_path)
    build_dir = Path(full_build["reference"]).parent  # the iiwa's FMUs, built once for the session
    assert cli.main(["scenario", "new", "--arm", "iiwa14", "--out", "x.toml"]) == 0
    assert cli.main(["scenario", "new", "--arm", "iiwa14", "--out", "x.toml"]) == 1
    assert cli.main(["scenario", "new", "--arm", "nosuch", "--out", "y.toml", "--force"]) == 1
    errors = capsys.readouterr().err.splitlines()
    assert errors[0] == "ilc-fmi: error: x.toml: exists; --force replaces it"
    assert errors[1].startswith("ilc-fmi: error: --arm nosuch: nosuch: no such arm") and len(errors) == 2
    assert cli.main(["simulate", "x.toml", "--trials", "4", "--build-dir", str(build_dir), "--out", "run",
                     "--quiet", "--summary-only"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    rms = [t["rms_all_deg"] for t in summary["trials"]]
    assert len(rms) == 4 and rms[3] <= rms[0] / 3
    assert summary["samples"] == 9665 and summary["range_deg"][1] > 1.0  # the 9.8 s lap, not a coarser one


def test_scenario_new_calls_a_link_that_points_nowhere_an_existing_file(tmp_path, monkeypatch, capsys):
    """A dangling link at --out exists as much as a file does: refused without --force, as arm fmu and
    arm import refuse it, before any work is done; nothing is written where it points."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.toml").symlink_to(tmp_path / "elsewhere.toml")
    assert cli.main(["scenario", "new", "--arm", "iiwa14", "--out", "x.toml"]) == 1
    assert capsys.readouterr().err == "ilc-fmi: error: x.toml: exists; --force replaces it\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.toml"] and (tmp_path / "x.toml").is_symlink()


@pytest.mark.parametrize("table, message", [
    ("direction = 2", r"\[reference\]\.direction: needs -1 or 1, has 2$"),
    ("semi_axis_x = 0.0", r"\[reference\]\.semi_axis_x: needs a length in m, above 0 and at most 1, has 0\.0$"),
    ("start_posture_deg = [0, 20]", r"\[reference\]\.start_posture_deg: needs a list of 7 finite numbers"),
    ("start_posture_deg = [0, 119, 0, -90, 0, 60, 0]", r"\[reference\]: the lap takes joint 2 [\d.]+ deg past its "
                                                       r"position limit$"),
    ("radius = 1", r"\[reference\]: unknown key\(s\) \['radius'\]"),
])
def test_a_bad_reference_table_is_refused_on_one_line(tmp_path, table, message):
    from ilc_fmi.arm import load_arm
    from ilc_fmi.build import build_task_reference
    from ilc_fmi.scenario.ssp import ScenarioError

    rows = {"start_posture_deg": "[0, 20, 0, -90, 0, 60, 0]", "semi_axis_x": "0.105", "semi_axis_y": "0.055",
            "direction": "-1"}
    key = table.split(" = ")[0]
    rows[key] = table.split(" = ")[1]
    source = tmp_path / "bad.toml"
    source.write_text("[reference]\n" + "".join(f"{k} = {v}\n" for k, v in rows.items()))
    with pytest.raises(ScenarioError, match=f"^{source}: " + message) as err:
        build_task_reference(source, tmp_path / "build", load_arm("iiwa14"), echo=lambda line: None)
    assert "\n" not in str(err.value)



def test_the_ik_accepts_a_miss_of_nanometres_and_refuses_one_in_millimetres():
    arm = yaw_pitch_pitch()
    p0, rotation = (np.array(v) for v in arm.tool_pose(arm.home))
    p0 = p0.ravel()
    # one Newton step allowed: it starts 5 nm from the target, below E.IK_ACCEPT, so the sample is met
    near = E.solve_ik(arm, [p0 + [5e-9, 0.0, 0.0]], rotation, arm.home, max_iter=1)
    assert np.linalg.norm(np.array(arm.tool_pose(near[0])[0]).ravel() - p0 - [5e-9, 0.0, 0.0]) < 5e-9
    with pytest.raises(E.IKError, match=r"^the inverse kinematics misses the ellipse at sample 0 of 1 by "
                                        r"0\.0005 mm \(out of reach or through a singularity\)$"):
        E.solve_ik(arm, [p0 + [5e-7, 0.0, 0.0]], rotation, arm.home, max_iter=1)
    with pytest.raises(E.IKError, match=r"misses the ellipse at sample 0 of 1 by [\d.]+e\+0\d mm"):
        E.solve_ik(arm, [p0 + [10.0, 0.0, 0.0]], rotation, arm.home)  # 10 m away: out of reach


def _import(tmp_path, relative, name, *options):
    from urdf_arm_model import robots_folder

    urdf = str(robots_folder() / relative)
    home = [o for o in options if o != "--force"]
    assert cli.main(["arm", "import", urdf, "--name", name, *(["--home", ",".join(home)] if home else []),
                     *(["--force"] if "--force" in options else [])]) == 0
    return tmp_path / f"{name}.toml"


def test_scenario_new_starts_from_the_home_rule_where_home_does_not_fit(tmp_path, monkeypatch):
    """An xArm 7 with home at all zeros (joint 4 11 deg from its limit): the lap starts from the home rule's
    posture instead, and the scenario says so."""
    monkeypatch.chdir(tmp_path)
    _import(tmp_path, "xarm_description/urdf/xarm7.urdf", "xarm7", *["0"] * 7)
    assert cli.main(["scenario", "new", "--arm", "./xarm7.toml", "--out", "x.toml"]) == 0
    text = Path("x.toml").read_text()
    spec = parse_toml(text, "x.toml", ValueError)
    assert spec["reference"]["start_posture_deg"] != [0.0] * 7
    assert "from the posture of the home rule of ilc_fmi/arm/posture.py, as no ellipse fits from home, down to" \
        in " ".join(line.lstrip("# ") for line in text.splitlines())
    # imported with the rule's home, the lap starts there, at the paper's size
    _import(tmp_path, "xarm_description/urdf/xarm7.urdf", "xarm7", "--force")
    assert cli.main(["scenario", "new", "--arm", "./xarm7.toml", "--out", "x.toml", "--force"]) == 0
    spec = parse_toml(Path("x.toml").read_text(), "x.toml", ValueError)
    home = [j["home_deg"] for j in parse_toml(Path("xarm7.toml").read_text(), "xarm7.toml", ValueError)["joints"]]
    assert spec["reference"]["start_posture_deg"] == pytest.approx(home, abs=1e-9)
    comments = " ".join(line.lstrip("# ") for line in Path("x.toml").read_text().splitlines())
    assert "from the arm's home posture," in comments


def test_an_imported_ur3_gets_a_scenario_that_runs(tmp_path, monkeypatch, build_dir):
    """Imported with the home rule's posture (all zeros is stretched out and singular), `scenario new` places
    the ellipse from home and its first trial tracks it."""
    monkeypatch.chdir(tmp_path)
    _import(tmp_path, "ur_description/urdf/ur3_robot.urdf", "ur3")
    assert cli.main(["scenario", "new", "--arm", "./ur3.toml", "--out", "ur3_lap.toml"]) == 0
    spec = parse_toml(Path("ur3_lap.toml").read_text(), "ur3_lap.toml", ValueError)
    home = [j["home_deg"] for j in parse_toml(Path("ur3.toml").read_text(), "ur3.toml", ValueError)["joints"]]
    assert spec["reference"]["start_posture_deg"] == pytest.approx(home, abs=1e-9)
    assert cli.main(["simulate", "ur3_lap.toml", "--trials", "1", "--build-dir", str(build_dir), "--out", "run",
                     "--quiet", "--summary-only"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["samples"] == 9665 and len(summary["trials"]) == 1
    assert 0.0 < summary["trials"][0]["rms_all_deg"] < 5.0  # tracked by PD feedback alone (1.2 deg measured)


# An inertial set's name that, pasted into `inertial_set = "..."` and `nominal_set = "..."`, ends the string, adds
# a [controller] law and opens a multi-line string that swallows the text up to the second paste.
INJECTING_NAME = 'x"\n[controller]\nlaw = "venv.__main__:X"\nswallow = """'


def test_the_written_source_holds_every_name_as_it_is(placed):
    arm, placement = placed
    hostile = replace(arm, name='arm "two"\n[x]', inertial_set=INJECTING_NAME)
    entry = 'arms/odd "name"\\\n.toml'
    spec = parse_toml(scenario_text(hostile, "mine", placement, arm_entry=entry), "mine.toml", ValueError)
    assert spec["plant"]["inertial_set"] == INJECTING_NAME and spec["controller"]["nominal_set"] == INJECTING_NAME
    assert "law" not in spec["controller"] and "swallow" not in spec["plant"] and spec["arm"] == entry
    assert 'arm "two"\n[x]' in spec["description"] and set(spec) == {"name", "description", "arm", "reference",
                                                                       "trials", "plant", "controller"}


def test_an_arm_file_whose_set_name_would_inject_a_law_is_refused_naming_the_file(tmp_path, monkeypatch, capsys):
    from ilc_fmi.locations import ARM_DIR

    monkeypatch.chdir(tmp_path)
    text = (ARM_DIR / "iiwa14.toml").read_text()
    first = re.search(r"^\[inertial_sets\.(\w+)\]", text, re.M).group(1)
    key = f"inertial_sets.{json.dumps(INJECTING_NAME)}"
    (tmp_path / "evil.toml").write_text(text.replace(f"inertial_sets.{first}", key).replace(
        'name = "iiwa14"', 'name = "evil"', 1))
    assert cli.main(["scenario", "new", "--arm", "evil.toml", "--out", "mine.toml"]) == 1
    assert cli.main(["arm", "show", "evil.toml"]) == 1
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 2 and all("evil.toml: inertial_sets: a set's name is a letter or _" in e for e in errors)
    assert not (tmp_path / "mine.toml").exists()
