"""The benchmarks' own pieces in a reduced mode: the synthetic chain of `python -m benchmarks joints` is an arm
the toolchain reads and whose generated dynamics equal Pinocchio's, the hand-written loop runs any arm, and an
arm's benchmark trial is a scenario source of that arm. Nothing about time is asserted."""

import numpy as np
import pytest

from benchmarks import dynamics, joints, python_loop
from benchmarks.common import shipped_arms, trial_plant, trial_sources
from ilc_fmi.arm import load_arm
from ilc_fmi.scenario.scenario_source import read_source, source_arm
from ilc_fmi.task.reference import JointMotion, joint_motion_reference


@pytest.mark.parametrize("n", [2, 3])
def test_the_synthetic_chain_has_n_joints_and_dynamics_equal_to_pinocchio(tmp_path, n):
    arm = load_arm(joints.chain_file(n, tmp_path))
    assert arm.n == n and arm.name == f"synthetic{n}"
    figures = dynamics.measure(arm, count=200)
    assert figures["aba"][3] < 1e-9 and figures["rnea"][3] < 1e-9  # max relative difference to Pinocchio


def test_the_fitted_exponent_is_that_of_a_power_law():
    ns = [2, 6, 7, 12]
    assert joints.exponent(ns, [3.0 * n**1.5 for n in ns]) == pytest.approx(1.5)


def test_the_hand_written_loop_tracks_the_reference_of_another_arm(tmp_path):
    arm = load_arm(joints.chain_file(2, tmp_path))
    reference = joint_motion_reference(arm, JointMotion(duration=2.0, samples=2001))  # a swing of 0.3 rad
    q, tau_ilc = python_loop.run_trial(reference, arm)
    assert tau_ilc.shape == (2001, 2)
    assert np.max(np.abs(q - reference.q_d[-1])) < 0.03  # rad, a tenth of the swing: the loop closes


@pytest.mark.parametrize("arm", shipped_arms())
def test_an_arm_trial_is_a_scenario_of_that_arm(tmp_path, arm):
    sources = trial_sources(arm, tmp_path)
    assert set(sources) == {"python", "native"}
    for implementation, source in sources.items():
        spec = read_source(source)
        assert source_arm(source, spec).name == arm
        assert spec["controller"]["implementation"] == implementation
        assert spec["plant"]["inertial_set"] == trial_plant(arm)["inertial_set"]
        assert len(spec["controller"]["Kp"]) == load_arm(arm).n and min(spec["controller"]["Kp"]) > 0
