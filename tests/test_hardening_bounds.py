"""Bounded work, every number checked once at reading, singular law settings refused before trial 0, and
nothing printed raw: the issue's items 6 to 10 (hardening, round 3), each as it was reproduced.

No test here times anything: the URDF import's scaling is shown by a file of 20 000 fixed links importing
within a test's normal time (quadratic, it took about 25 s); `python -m benchmarks urdf_import` measures it.
"""

import math
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from test_untrusted_readers import one_line_error

from ilc_fmi.arm import ArmError, load_arm
from ilc_fmi.arm.listing import arm_text
from ilc_fmi.arm.urdf import UrdfError, arm_toml, read_chain
from ilc_fmi.cli import main
from ilc_fmi.files.toml_file import parse_toml
from ilc_fmi.laws import law, norm_optimal
from ilc_fmi.run.master import TrialFailed
from ilc_fmi.run.simulate import _Memories, simulate
from ilc_fmi.scenario.scenario_source import read_source
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.text.printed import MAX_LINE, escaped, names, one_line

TWO_LINK = Path(__file__).with_name("arms") / "two_link.toml"
INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
            '</inertial>')
SMALL = ('<inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/>'
         '</inertial>')
C0_C1_DEL = [chr(c) for c in [*range(0x20), 0x7F, *range(0x80, 0xA0)]]


def urdf(tmp_path, joint="", links="", axis="0 0 1", limit='<limit lower="-1" upper="1" velocity="1" effort="1"/>',
         inertial=INERTIAL, name="robot.urdf"):
    """A one-joint URDF (base -> moved), with `links` and `joint` text added."""
    path = tmp_path / name
    path.write_text(f'<robot name="r"><link name="base"/><link name="moved">{inertial}</link>{links}'
                    f'<joint name="j" type="revolute"><parent link="base"/><child link="moved"/>'
                    f'<axis xyz="{axis}"/>{limit}</joint>{joint}</robot>', encoding="utf-8")
    return path


def arm_file(tmp_path, old, new, name="two_link"):
    text = TWO_LINK.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


# --- 6. bounded work: URDF import linear in the fixed links, error lines bounded ------------------------------

def test_a_urdf_of_20000_fixed_links_imports_them_all(tmp_path):
    count = 20_000
    links = "".join(f'<link name="f{k}">{SMALL}</link><joint name="fj{k}" type="fixed"><parent link="moved"/>'
                    f'<child link="f{k}"/><origin xyz="0 0 0.001"/></joint>' for k in range(count))
    chain = read_chain(urdf(tmp_path, links=links))
    assert chain.folded == [f"fj{k}" for k in range(count)]  # in the file's order
    assert chain.joints[0].inertial.mass == pytest.approx(1 + 0.01 * count)
    path = tmp_path / "arm.toml"
    text = arm_toml(chain, "arm").replace("# qd_max_deg_s = ?", "qd_max_deg_s = 1.0")
    path.write_text(text, encoding="utf-8")
    assert load_arm(path).inertial_sets["urdf"][0].mass == pytest.approx(1 + 0.01 * count)


def test_many_unconnected_links_give_a_short_line_that_counts_the_rest(tmp_path, capsys, monkeypatch):
    count = 50_000
    path = tmp_path / "robot.urdf"
    path.write_text('<robot name="r">' + "".join(f'<link name="link{k}"/>' for k in range(count)) + "</robot>")
    monkeypatch.chdir(tmp_path)
    line = one_line_error(capsys, ["arm", "import", path, "--name", "arm"])
    assert f"{count} root links (link0, link1," in line and f"link9 ... and {count - 10} more)" in line, line
    assert len(line) < 300
    assert not (tmp_path / "arm.toml").exists()


def test_an_error_line_is_cut_and_says_how_much_was_left_out():
    line = one_line("x" * 10 * MAX_LINE)
    assert line == "x" * MAX_LINE + f" ... and {9 * MAX_LINE} more characters"
    assert one_line("a\n  b\tc") == "a b c"
    assert names(["a", "b", "c"], limit=2) == "a, b ... and 1 more" and names(["a", "b"], limit=2) == "a, b"


# --- 7. one line where tracebacks were ----------------------------------------------------------------------

def test_an_arm_file_with_a_400_digit_integer_is_one_line(tmp_path, capsys):
    path = arm_file(tmp_path, "tau_max = 60.0", "tau_max = " + "9" * 400)
    line = one_line_error(capsys, ["arm", "show", path])
    assert f"{path}: joints[1].tau_max: an integer beyond TOML's 64-bit integers" in line, line
    path = arm_file(tmp_path, "tau_max = 60.0", "tau_max = " + "9" * 5000)  # more digits than Python converts
    assert f"{path}: not valid TOML: Exceeds the limit (4300 digits)" in one_line_error(capsys, ["arm", "show", path])


@pytest.mark.parametrize("control", ["\\u0000", "\\u0001", "\\u001b"])
def test_an_arm_title_with_a_control_character_is_one_line_before_any_build(tmp_path, capsys, monkeypatch, control):
    path = arm_file(tmp_path, 'title = "Synthetic', f'title = "Synthetic{control}')
    monkeypatch.chdir(tmp_path)
    line = one_line_error(capsys, ["arm", "fmu", path, "--out", tmp_path / "two_link.fmu",
                                   "--build-dir", tmp_path / "build"])
    assert f"{path}: title: must not hold the control character U+00{control[-2:].upper()}" in line, line
    assert not (tmp_path / "two_link.fmu").exists() and not (tmp_path / "build").exists()


def test_a_scenario_with_a_400_digit_gamma_is_one_line(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("[controller]\ngamma = " + "9" * 400 + "\n")
    with pytest.raises(ScenarioError, match=r"big\.toml: controller\.gamma: an integer beyond TOML's 64-bit"):
        read_source(path)


def test_toml_integers_are_toms_64_bit_ones_wherever_they_are():
    with pytest.raises(ValueError, match=r"^f\.toml: x\[2\]\.a: an integer beyond"):
        parse_toml(f"x = [1, {{a = {2**63}}}]", "f.toml", ValueError)
    with pytest.raises(ValueError, match=r"^f\.toml: t\.y: an integer beyond"):
        parse_toml(f"[t]\ny = {-(2**63) - 1}", "f.toml", ValueError)
    assert parse_toml(f"x = [{2**63 - 1}, {-(2**63)}]", "f.toml", ValueError) == {"x": [2**63 - 1, -(2**63)]}


@pytest.mark.parametrize("value, message", [
    ("1e12", "controller.q_filter_cutoff = 1000000000000.0 Hz must be below the Nyquist frequency"),
    ("1e-12", "controller.q_filter_cutoff = 1e-12 Hz must be at least one period over the trial"),
])
def test_analyze_refuses_a_q_filter_it_cannot_make_in_one_line(make_short_archive, tmp_path, capsys, value,
                                                              message):
    archive = Path(shutil.copy(make_short_archive(), tmp_path / "short.ssp"))  # alone: no source to repack
    line = one_line_error(capsys, ["analyze", archive, "--route", "model", "--out", tmp_path / "out",
                                   "--set", f"controller.q_filter_cutoff={value}"])
    assert f"{archive}: {message}" in line, line


# --- 8. every number finite and in range at reading -----------------------------------------------------------

def test_a_huge_urdf_axis_is_normalised_without_overflow(tmp_path):
    chain = read_chain(urdf(tmp_path, axis="1e308 1e308 0"))
    np.testing.assert_allclose(chain.joints[0].axis, [math.sqrt(0.5), math.sqrt(0.5), 0.0])
    path = tmp_path / "arm.toml"
    path.write_text(arm_toml(chain, "arm").replace("# qd_max", "qd_max"), encoding="utf-8")
    np.testing.assert_allclose(load_arm(path).joints[0].axis, [math.sqrt(0.5), math.sqrt(0.5), 0.0])


@pytest.mark.parametrize("change, message", [
    (dict(limit='<limit lower="-1e308" upper="1e308"/>'),
     r'joint j <limit>: lower="-1e308" is not 1 finite number within \+-628\.319'),
    (dict(inertial=INERTIAL.replace('ixx="0.01"', 'ixx="1e308"')),
     r'link moved <inertial> <inertia>: ixx="1e308" is not 1 finite number within \+-10000'),
    (dict(inertial=INERTIAL.replace('value="1"', 'value="1e308"')),
     r'link moved <inertial> <mass>: value="1e308" is not 1 finite number within \+-10000'),
    (dict(inertial=INERTIAL.replace("<mass", '<origin xyz="1e308 0 0"/><mass')),
     r'link moved <inertial> <origin>: xyz="1e308 0 0" is not 3 finite numbers within \+-100'),
    (dict(joint='<link name="tip"/><joint name="t" type="fixed"><parent link="moved"/><child link="tip"/>'
                '<origin xyz="0 0 1e308"/></joint>'),
     r'joint t <origin>: xyz="0 0 1e308" is not 3 finite numbers within \+-100'),
    # two links each within range, together beyond what an arm file holds
    (dict(joint=''.join(f'<link name="f{k}"><inertial><mass value="6000"/><inertia ixx="1" iyy="1" izz="1" ixy="0" '
                        f'ixz="0" iyz="0"/></inertial></link><joint name="fj{k}" type="fixed"><parent link="moved"/>'
                        f'<child link="f{k}"/></joint>' for k in range(2))),
     r"link moved \(moved by joint j\) and the links fixed to it: mass together beyond 10000 kg"),
    (dict(joint='<link name="f0"/><joint name="fj0" type="fixed"><parent link="moved"/><child link="f0"/>'
                '<origin xyz="60 0 0"/></joint><link name="f1"/><joint name="fj1" type="fixed"><parent link="f0"/>'
                '<child link="f1"/><origin xyz="60 0 0"/></joint>'),
     r"link f1: its placement in link moved is beyond 100 m"),
])
def test_urdf_numbers_beyond_an_arm_are_refused_at_reading(tmp_path, change, message):
    path = urdf(tmp_path, **change)
    with pytest.raises(UrdfError, match=f"^{path}: {message}"):
        chain = read_chain(path, tip="f1" if "f1: its" in message else None)
        arm_toml(chain, "arm")


@pytest.mark.parametrize("old, new, message", [
    ("mass = 3.0", "mass = 1e308", r"inertial_sets\.\w+\.links\[1\]\.mass: must be a finite number within \+-10000"),
    ("xyz = [0.05, 0.0, 0.02]", "xyz = [1e308, 0.0, 0.02]", r"tool\.xyz: must be a list of 3 finite numbers within "
                                                          r"\+-100, has \[1e\+308, 0\.0, 0\.02\]"),
    ("a = 0.3", "a = 1e308", r"joints\[1\]\.a: must be a finite number within \+-100"),
    ("q_min_deg = -150.0", "q_min_deg = -1e308", r"joints\[1\]\.q_min_deg: must be a finite number within \+-36000"),
    ("tau_max = 60.0", "tau_max = 1e308", r"joints\[1\]\.tau_max: must be a finite number within \+-1e\+06"),
    ("tau_max = 60.0", "tau_max = 9223372036854775807", r"joints\[1\]\.tau_max: must be a finite number"),
    ('convention = "standard-dh"', 'convention = "standard-dh"\ngravity = 1e308', r"gravity: must be a finite"),
])
def test_arm_file_numbers_beyond_an_arm_are_refused_at_reading(tmp_path, old, new, message):
    path = arm_file(tmp_path, old, new)
    with pytest.raises(ArmError, match=f"^{path}: {message}"):
        load_arm(path)


# --- 9. settings no law can work with: refused before trial 0, no private path -------------------------------

@pytest.mark.parametrize("overrides, message", [
    ({"controller.q_filter_cutoff": "1e-12"}, "controller.q_filter_cutoff = 1e-12 Hz must be at least one period"),
    ({"controller.law": "norm-optimal", "controller.norm_optimal_qe": "[0, 0, 0, 0, 0, 0, 0]"},
     "controller.norm_optimal_qe[1] = 0.0 must be finite and positive for law = 'norm-optimal'"),
    ({"controller.law": "norm-optimal", "controller.norm_optimal_qe[3]": "0"},
     "controller.norm_optimal_qe[3] = 0.0 must be finite and positive"),
    ({"controller.law": "norm-optimal", "controller.Kp[1]": "1e-300"},
     "controller.Kp[1] = 1e-300, norm_optimal_qe[1] = 1.0 and norm_optimal_r[1] = 0.1 make the weight R = r Qe / "
     "Kp^2 = inf"),
])
def test_a_setting_that_makes_the_law_singular_is_refused_before_trial_0(make_short_archive, tmp_path, overrides,
                                                                          message):
    archive = make_short_archive()
    with pytest.raises(ScenarioError) as refused:
        simulate(archive, tmp_path / "out", trials=1, echo=lambda line: None, overrides=overrides)
    assert str(refused.value).startswith(f"{archive}: {message}"), refused.value
    assert not (tmp_path / "out").exists()  # refused before the results folder was taken


def test_the_laws_refuse_singular_settings_when_the_fmu_initialises():
    with pytest.raises(ValueError, match="q_filter_cutoff = 1e-12 Hz must be at least one period over the trial"):
        law.Trial(*[np.zeros((1000, 2))] * 4, law.Gains(Kp=[1.0, 1.0], Kd=[1.0, 1.0], gamma=0.5,
                                                         q_filter_cutoff=1e-12), 1e-3)
    with pytest.raises(ValueError, match=r"norm_optimal_qe\[2\] = 0.0 must be finite and positive"):
        norm_optimal.check_weights([1.0, 1.0], [1.0, 0.0], [0.1, 0.1])
    with pytest.raises(ValueError, match=r"Kp\[1\] = 1e\+200, .* R = r Qe / Kp\^2 = 0 "):
        norm_optimal.check_weights([1e200, 1.0], [1.0, 1.0], [0.1, 0.1])
    norm_optimal.check_weights([300.0, 1e-3], [1.0, 2.0], [0.1, 1e-6])  # small and large, but floats: taken


def test_a_controllers_message_names_the_results_folder_not_the_private_one(tmp_path):
    memories = _Memories(SimpleNamespace(out=Path("results") / "short"), tmp_path)
    failed = memories.public(TrialFailed(0, 9.8, f"controller: {memories.path(1)}: not written, Singular matrix"))
    assert str(failed) == "trial 0 stopped at t = 9.8000 s: controller: results/short/tau_ilc_001.npy: not written, " \
        "Singular matrix"
    assert str(tmp_path) not in str(failed)


# --- 10. control characters escaped in everything printed --------------------------------------------------

def test_escaping_turns_every_control_character_into_its_escape_and_keeps_printable_unicode():
    text = "".join(C0_C1_DEL) + "é µ 学 \u2603"
    out = escaped(text)
    assert not any(c in out for c in C0_C1_DEL)
    assert out.startswith("\\x00\\x01") and "\\x1b" in out and "\\x7f" in out and "\\x9b" in out
    assert out.endswith("é µ 学 \u2603")
    assert escaped("a\nb\tc", lines=True) == "a\nb\tc" and escaped("a\nb") == "a\\x0ab"


def test_arm_show_prints_titles_and_joint_names_escaped(tmp_path, capsys):
    osc = "\u009d0;pwned\u009c"  # C1 OSC ... ST: sets a terminal's title; TOML and the arm reader allow it
    text = TWO_LINK.read_text(encoding="utf-8").replace('title = "Synthetic', f'title = "{osc}Synthetic', 1)
    text = text.replace('name = "j1"', f'name = "j1{osc}"', 1)
    path = tmp_path / "two_link.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["arm", "show", str(path)]) == 0
    out = capsys.readouterr().out
    listing = arm_text(load_arm(path))
    for shown in (out, listing):
        assert not any(c in shown for c in C0_C1_DEL if c not in "\n"), shown
        assert "\\x9d0;pwned\\x9cSynthetic" in shown and "j1\\x9d0;pwned\\x9c" in shown


def test_a_set_name_with_an_escape_sequence_is_refused_naming_it_escaped(tmp_path, capsys):
    text = TWO_LINK.read_text(encoding="utf-8")
    sets = [line for line in text.splitlines() if line.startswith("[inertial_sets.")]
    path = tmp_path / "two_link.toml"
    path.write_text(text.replace(sets[0], '[inertial_sets."a\\u001b]0;pwned\\u0007"]', 1), encoding="utf-8")
    line = one_line_error(capsys, ["arm", "show", path])
    assert "a set's name is a letter or _" in line and "a\\x1b]0;pwned\\x07" in line, line


def test_an_error_line_holds_no_control_character(tmp_path, capsys, monkeypatch):
    path = tmp_path / "robot.urdf"  # XML 1.0 holds no C0 character but tab and newlines; C1 it does
    path.write_text('<robot name="r"><link name="a&#x9d;0;pwned&#x9c;"/><link name="b&#x9b;2J"/></robot>')
    monkeypatch.chdir(tmp_path)
    line = one_line_error(capsys, ["arm", "import", path, "--name", "arm"])
    assert "2 root links (a\\x9d0;pwned\\x9c, b\\x9b2J)" in line, line
    assert not any(c in line for c in C0_C1_DEL)


def test_thousands_of_locked_joints_are_one_warning_line(tmp_path, capsys, monkeypatch):
    count = 2000
    links = "".join(f'<link name="finger{k}">{SMALL}</link><joint name="f{k}" type="continuous"><parent link="moved"/>'
                    f'<child link="finger{k}"/></joint>' for k in range(count))
    path = urdf(tmp_path, links=links)
    monkeypatch.chdir(tmp_path)
    assert main(["arm", "import", str(path), "--name", "arm", "--tip", "moved"]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "off the chain" in line]
    assert len(warnings) == 1 and len(warnings[0]) < 400, warnings
    assert "joints f0 (continuous), f1 (continuous)," in warnings[0]
    assert f"f9 (continuous) ... and {count - 10} more are off the chain: locked at 0" in warnings[0]


def test_the_measured_route_names_no_private_folder_when_a_trial_fails(monkeypatch):
    from ilc_fmi.analysis import measured

    class FailingMaster:
        def __init__(self, scenario, time):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def run_trial(self, trial, parameters, progress, start):
            raise TrialFailed(trial, 9.8, f"controller: {parameters['memory_out']}: not written, Singular matrix")

    monkeypatch.setattr(measured, "Master", FailingMaster)
    monkeypatch.setattr(measured, "trial_start", lambda scenario, reference, memory: None)
    reference = SimpleNamespace(time=np.arange(4) * 1e-3)
    with pytest.raises(TrialFailed) as failed:
        measured.measured_responses(None, reference, "reference.csv", np.zeros((4, 2)))
    assert failed.value.message == "controller: the identification's next.npy: not written, Singular matrix"
