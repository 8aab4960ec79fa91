"""A scenario of an arm other than the iiwa (`arm = ...`): packed with that arm's FMUs and reference, it runs its
trials and learns, with either controller."""

from pathlib import Path

import numpy as np
import pytest

from ilc_fmi.arm import load_arm
from ilc_fmi.build import build_reference
from ilc_fmi.fmu.controller import build_controller_fmu, build_native_controller_fmu
from ilc_fmi.fmu.plant import build_plant_fmu
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import build_scenario, source_arm
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.task.reference_file import read_reference

TWO_LINK = Path(__file__).with_name("arms") / "two_link.toml"
SOURCE = """
name = "two_link_demo"
arm = "{arm}"
[trials]
count = 2
seed = 3
[plant]
inertial_set = "heavier"
damping = [0.4, 0.3]
[controller]
implementation = "{implementation}"
Kp = [300.0, 150.0]
Kd = [30.0, 15.0]
gamma = 0.8
"""


@pytest.fixture(scope="module")
def two_link_fmus(build_dir):
    arm = load_arm(TWO_LINK)
    folder = build_dir / "arms" / arm.name
    reference = build_reference(build_dir, echo=lambda line: None, arm=arm)
    quiet = lambda message: None  # noqa: E731
    return {"reference": reference, "plant": build_plant_fmu(folder, arm=arm, progress=quiet),
            "python": build_controller_fmu(folder, reference, arm=arm),
            "native": build_native_controller_fmu(folder, reference, progress=quiet, arm=arm)}


def _archive(tmp_path, fmus, implementation):
    """The scenario, its arm file beside it in arms/ and named by a path relative to the source."""
    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / TWO_LINK.name).write_bytes(TWO_LINK.read_bytes())
    source = tmp_path / "two_link_demo.toml"
    source.write_text(SOURCE.format(arm=f"arms/{TWO_LINK.name}", implementation=implementation))
    return build_scenario(source, fmus["plant"], fmus["python"], fmus["reference"], tmp_path / "two_link_demo.ssp",
                          native_controller_fmu=fmus["native"])


@pytest.mark.parametrize("implementation", ["python", "native"])
def test_a_two_link_scenario_runs_and_learns(tmp_path, two_link_fmus, implementation):
    archive = _archive(tmp_path, two_link_fmus, implementation)
    scenario = load_scenario(archive, tmp_path / "work")
    assert scenario.arm.name == "two_link" and scenario.arm.n == 2
    assert "resources/two_link.fmu" in scenario.members
    summary = simulate(archive, out=tmp_path / "out", echo=lambda line: None, plots=False, signals=False)
    rms = [trial["rms_all_deg"] for trial in summary["trials"]]
    assert len(rms) == 2 and all(len(t["max_abs_error_deg"]) == 2 for t in summary["trials"])
    assert np.isfinite(rms).all() and rms[1] < 0.7 * rms[0]
    assert np.load(tmp_path / "out" / "tau_ilc_001.npy").shape[1] == 2


def test_a_list_needs_one_value_per_joint_of_the_scenario_arm(tmp_path, two_link_fmus):
    source = tmp_path / "bad.toml"
    source.write_text(f'arm = "{TWO_LINK}"\n[controller]\nKp = [1.0, 2.0, 3.0]\n')
    with pytest.raises(ScenarioError, match=r"Kp: a list needs 2 values \(one per joint of two_link\), has 3"):
        build_scenario(source, two_link_fmus["plant"], two_link_fmus["python"], two_link_fmus["reference"],
                       tmp_path / "bad.ssp")


def test_an_unknown_arm_is_one_line_naming_the_source(tmp_path):
    source = tmp_path / "bad.toml"
    source.write_text('arm = "no_such_arm"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml: arm: no_such_arm: no such arm"):
        source_arm(source)


def test_a_twelve_joint_scenario_learns_the_same_with_both_controllers(tmp_path, build_dir):
    chain12 = Path(__file__).with_name("arms") / "chain12.toml"
    arm = load_arm(chain12)
    folder = build_dir / "arms" / arm.name
    quiet = lambda message: None  # noqa: E731
    reference = build_reference(build_dir, echo=quiet, arm=arm)
    plant = build_plant_fmu(folder, arm=arm, progress=quiet)
    python = build_controller_fmu(folder, reference, arm=arm)
    native = build_native_controller_fmu(folder, reference, progress=quiet, arm=arm)
    learned = {}
    for implementation in ("python", "native"):
        source = tmp_path / f"chain12_{implementation}.toml"
        source.write_text(f'arm = "{chain12}"\n[trials]\ncount = 2\n[plant]\narmature = {[0.3] * 12}\n'
                          f'[controller]\nimplementation = "{implementation}"\nKp = {[60.0] * 12}\n'
                          f'Kd = {[6.0] * 12}\ngamma = 0.8\n')
        archive = build_scenario(source, plant, python, reference, source.with_suffix(".ssp"),
                                 native_controller_fmu=native)
        out = tmp_path / implementation
        rms = [t["rms_all_deg"] for t in simulate(archive, out=out, echo=quiet, plots=False, signals=False)["trials"]]
        assert rms[1] < 0.7 * rms[0]
        learned[implementation] = np.load(out / "tau_ilc_002.npy")
    assert learned["python"].shape == (len(read_reference(reference).time), 12)
    # bit for bit here, with numpy's BLAS kernel with or without fused multiply-adds alike: at the reference's
    # step the law and the rnea round the same on both sides; 1e-12 N.m leaves another libm's last bits room
    np.testing.assert_allclose(learned["native"], learned["python"], rtol=0, atol=1e-12)
