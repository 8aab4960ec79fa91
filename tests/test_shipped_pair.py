"""The plant and controller FMUs `ilc-fmi build` makes for an arm, connected with every default: the plant starts on
the controller's bundled reference (its q0 defaults to q_d(0)), so the first torque holds the reference's start
with no feedback kick. A plant FMU made alone (`ilc-fmi arm fmu`) keeps the arm file's home posture."""

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from iiwa import IIWA

from ilc_fmi.build import build_arm
from ilc_fmi.task.reference_file import read_reference

JOINTS = range(1, 8)


@pytest.fixture(scope="module")
def shipped(tmp_path_factory):
    return build_arm(tmp_path_factory.mktemp("shipped"), "iiwa14", echo=lambda line: None)


def _start(fmu, names):
    variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    return np.array([float(variables[name].start) for name in names])


def test_the_plant_of_the_pair_starts_on_the_reference_and_says_so(shipped):
    q_d0 = read_reference(shipped["reference"]).q_d[0]
    assert np.degrees(np.max(np.abs(q_d0 - IIWA.home))) > 10  # the case at hand: home is far from q_d(0)
    for edition in ("plant", "plant_fmi3"):
        variables = {v.name: v for v in read_model_description(str(shipped[edition])).modelVariables}
        if edition == "plant":
            np.testing.assert_array_equal(_start(shipped[edition], [f"q0[{i}]" for i in JOINTS]), q_d0)
            assert "q_d(0), the first sample of the reference built with it" in variables["q0[1]"].description
        else:
            np.testing.assert_array_equal(np.array(variables["q0"].start.split(), dtype=float), q_d0)


def test_a_plant_made_alone_keeps_the_arms_home(plant_fmu):
    np.testing.assert_array_equal(_start(plant_fmu, [f"q0[{i}]" for i in JOINTS]), IIWA.home)


def _slave(fmu, name, tmp_path):
    description = read_model_description(str(fmu))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(tmp_path / name)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def _first_steps(shipped, controller, tmp_path, plant_start):
    """(the torque read in initialization mode, the largest |tau_fb| over the first steps) of the pair."""
    plant, p = _slave(shipped["plant"], "plant", tmp_path)
    ctrl, c = _slave(shipped[controller], "controller", tmp_path)
    plant.setReal([p[name] for name in plant_start], list(plant_start.values()))
    q, qd, tau = ([p[f"{stem}[{i}]"] for i in JOINTS] for stem in ("q", "qd", "tau"))
    ctrl_in = [c[f"{stem}[{i}]"] for stem in ("q", "qd") for i in JOINTS]
    tau_c, tau_fb = ([c[f"{stem}[{i}]"] for i in JOINTS] for stem in ("tau", "tau_fb"))
    ctrl.setReal(ctrl_in, plant.getReal(q + qd))
    first_tau = np.array(ctrl.getReal(tau_c))
    plant.setReal(tau, list(first_tau))
    plant.exitInitializationMode()
    ctrl.exitInitializationMode()
    kick = np.abs(ctrl.getReal(tau_fb))
    dt = float(read_model_description(str(shipped[controller])).defaultExperiment.stepSize)
    for k in range(3):  # the first steps track: the feedback stays small
        ctrl.setReal(ctrl_in, plant.getReal(q + qd))
        ctrl.doStep(k * dt, dt)
        kick = np.maximum(kick, np.abs(ctrl.getReal(tau_fb)))
        plant.setReal(tau, ctrl.getReal(tau_c))
        plant.doStep(k * dt, dt)
    for slave in (plant, ctrl):
        slave.terminate()
        slave.freeInstance()
    return first_tau, kick


@pytest.mark.parametrize("controller", ["controller", "controller_native"])
def test_the_pair_connected_with_every_default_starts_without_a_kick(shipped, tmp_path, controller):
    first_tau, kick = _first_steps(shipped, controller, tmp_path / "defaults", {})
    assert abs(first_tau[1]) > 10.0  # tau_id(0) holds the arm against gravity
    assert np.max(kick) < 0.1, kick  # N.m
    # the plant at the arm's home instead, as before: the kick this avoids
    home = {f"q0[{i}]": q for i, q in zip(JOINTS, IIWA.home)}
    _, kick_from_home = _first_steps(shipped, controller, tmp_path / "home", home)
    assert kick_from_home[5] > 20.0, kick_from_home
