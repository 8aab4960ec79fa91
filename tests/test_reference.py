"""The ellipse reference: the paper's sampling, exact inverse kinematics, limits, filtered derivatives."""

import numpy as np
import pytest
from iiwa import IIWA, kinematics_functions

from ilc_fmi.task.reference import Ellipse, ellipse_reference, table_ii, timing_law, tool_path
from ilc_fmi.task.reference_file import Reference, ReferenceError, columns, read_reference, write_reference


@pytest.fixture(scope="module")
def reference():
    return ellipse_reference()


def test_sampling_is_the_papers(reference):
    assert len(reference) == 9665
    assert reference.time[0] == 0.0 and reference.time[-1] == pytest.approx(9.8, abs=1e-12)
    np.testing.assert_allclose(np.diff(reference.time), 9.8 / 9664, rtol=1e-9)


def test_tool_point_is_on_the_ellipse_with_constant_orientation(reference):
    pose, _ = kinematics_functions()
    ellipse = Ellipse()
    start, rotation0 = (v.full() for v in pose(reference.q_d[0]))
    path = tool_path(ellipse, start.ravel(), reference.time)
    position_error = 0.0
    angle_error = 0.0
    for q, target in zip(reference.q_d, path):
        p, rotation = (v.full() for v in pose(q))
        position_error = max(position_error, np.linalg.norm(p.ravel() - target))
        cos_angle = (np.trace(rotation0.T @ rotation) - 1.0) / 2.0
        angle_error = max(angle_error, np.arccos(min(1.0, cos_angle)))
    assert position_error < 1e-6
    assert angle_error < 1e-6
    # The path really is an ellipse of the given semi-axes in a horizontal plane.
    assert np.ptp(path[:, 0]) == pytest.approx(2 * ellipse.semi_axis_x, rel=1e-6)
    assert np.ptp(path[:, 1]) == pytest.approx(2 * ellipse.semi_axis_y, rel=1e-6)
    assert np.ptp(path[:, 2]) == 0.0


def test_joint_limits_are_respected(reference):
    robot = IIWA
    assert np.all(reference.q_d > robot.q_min) and np.all(reference.q_d < robot.q_max)
    assert np.all(np.abs(reference.qd_d) < robot.qd_max)


def test_derivatives_agree_with_the_positions(reference):
    dt = reference.dt
    # The zero-phase filter has no lag: qd_d matches the plain central difference of q_d to well
    # below the speeds involved (about 0.3 rad/s peak), and integrates back to q_d.
    qd_fd = np.gradient(reference.q_d, dt, axis=0)
    assert np.abs(reference.qd_d - qd_fd).max() < 1e-4 * np.abs(qd_fd).max() + 1e-6
    q_integrated = reference.q_d[0] + np.cumsum((reference.qd_d[1:] + reference.qd_d[:-1]) / 2 * dt, axis=0)
    assert np.abs(q_integrated - reference.q_d[1:]).max() < 1e-5
    qdd_fd = np.gradient(reference.qd_d, dt, axis=0)
    assert np.abs(reference.qdd_d - qdd_fd).max() < 1e-3 * np.abs(qdd_fd).max() + 1e-6
    # Starts and ends at rest (A2 can hold).
    assert np.abs(reference.qd_d[[0, -1]]).max() < 1e-3
    assert np.abs(reference.qd_d).max() > 0.1


def test_joint_ranges_are_close_to_table_ii(reference):
    for joint, q_ours, q_paper, _, _ in table_ii(reference):
        range_ours, range_paper = q_ours[1] - q_ours[0], q_paper[1] - q_paper[0]
        # Large motions within 15 % of the paper's range; small ones within 2 degrees.
        assert abs(range_ours - range_paper) < max(0.15 * range_paper, 2.0), joint
        assert abs(np.mean(q_ours) - np.mean(q_paper)) < max(0.15 * range_paper, 2.5), joint


def test_timing_law_is_smooth_and_monotone():
    tau = np.linspace(0.0, 1.0, 100001)
    s = timing_law(tau, 0.3)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0, abs=1e-15)
    speed = np.gradient(s, tau)
    assert np.all(speed >= -1e-12)
    assert speed.max() == pytest.approx(1 / 0.7, rel=1e-6)
    assert np.abs(np.diff(speed)).max() < 1e-3  # continuous speed


def test_reference_file_round_trips_bit_for_bit(reference, tmp_path):
    path = tmp_path / "reference.csv"
    write_reference(path, reference)
    back = read_reference(path)
    for name in ("time", "q_d", "qd_d", "qdd_d"):
        assert np.array_equal(getattr(back, name), getattr(reference, name))


@pytest.mark.parametrize(
    "content, message",
    [
        ("", "header"),
        ("time,q\n0,1\n", "header"),
        (None, "non-finite"),
        (None, "equally spaced"),
    ],
)
def test_bad_reference_files_give_one_line_errors(tmp_path, reference, content, message):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content)
    else:
        write_reference(path, reference)
        lines = path.read_text().splitlines()
        if message == "non-finite":
            cells = lines[5].split(",")
            cells[3] = "nan"
            lines[5] = ",".join(cells)
        else:
            del lines[100]
        path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReferenceError) as err:
        read_reference(path)
    assert str(path) in str(err.value) and message in str(err.value) and "\n" not in str(err.value)


def test_missing_reference_file(tmp_path):
    with pytest.raises(ReferenceError, match="cannot read"):
        read_reference(tmp_path / "nothing.csv")


@pytest.mark.parametrize("n_joints", [1, 2, 12])
def test_references_of_any_number_of_joints_read_their_joints_from_the_header(tmp_path, n_joints):
    rng = np.random.default_rng(n_joints)
    written = Reference(np.arange(20) * 0.01, *(rng.normal(size=(20, n_joints)) for _ in range(3)))
    path = tmp_path / "reference.csv"
    write_reference(path, written)
    assert path.read_text().splitlines()[0] == ",".join(columns(n_joints))
    for back in (read_reference(path), read_reference(path, n_joints)):
        assert back.n_joints == n_joints
        for name in ("time", "q_d", "qd_d", "qdd_d"):
            assert np.array_equal(getattr(back, name), getattr(written, name))
    with pytest.raises(ReferenceError) as err:
        read_reference(path, n_joints + 1)
    assert str(err.value) == f"{path}: reference has {n_joints} joints, expected {n_joints + 1}"


@pytest.mark.parametrize("header", ["time", "time,q_d[1],qd_d[1]", "time,q_d[1],qd_d[2],qdd_d[1]",
                                    "time,q_d[1],q_d[2],qd_d[1],qd_d[2],qdd_d[1],qdd_d[2],x"])
def test_a_header_of_no_number_of_joints_is_refused(tmp_path, header):
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n0,1,2,3\n")
    with pytest.raises(ReferenceError) as err:
        read_reference(path)
    assert str(err.value) == f"{path}: header is not 'time,q_d[1],...,q_d[n],qd_d[1],...,qdd_d[n]' for n joints"
    with pytest.raises(ReferenceError) as err:
        read_reference(path, 2)
    assert str(err.value) == f"{path}: header is not 'time,q_d[1],...' with 7 columns"
