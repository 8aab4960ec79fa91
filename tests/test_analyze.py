"""`ilc-fmi analyze`: the trial-to-trial map by the linearised model and through the FMUs.

The measured route is the independent reference of the model route: pulses in tau_ilc through the FMUs
themselves, the same seed and trial with and without them. On the shipped scenarios the two agree to
0.005 in every figure (per-joint gains and the MIMO gain); the tests allow 0.01. What separates them is
what the linearisation leaves out: it runs along q_d while the trial runs along q (a few degrees off
in a trial without learned torque), where the smooth Coulomb friction's slope differs (with friction and
jitter off the routes agree to 0.002).
"""

import json
import shutil

import numpy as np
import pytest

from ilc_fmi.analysis import siso, trial_map
from ilc_fmi.analysis.analyze import analyze
from ilc_fmi.analysis.linearised import responses
from ilc_fmi.analysis.loop import Loop, command_delays
from ilc_fmi.cli import main

ROUTE_TOLERANCE = 0.01


def test_the_model_and_the_fmus_give_the_same_map_on_ellipse(native_archives, tmp_path, capsys):
    archive = native_archives["ellipse"]
    assert main(["analyze", str(archive), "--model", "plant", "--json", "--out", str(tmp_path)]) == 0
    found = json.loads(capsys.readouterr().out)
    model, measured = found["model"], found["measured"]
    for route in (model, measured):
        assert len(route["per_joint_max_gain"]) == 7 and isinstance(route["monotonic"], bool)
        assert route["mimo_max_gain"] >= max(route["per_joint_max_gain"]) - 1e-12
        assert 0.0 < route["peak_frequency_hz"] < 500.0
    np.testing.assert_allclose(model["per_joint_max_gain"], measured["per_joint_max_gain"], atol=ROUTE_TOLERANCE)
    assert model["mimo_max_gain"] == pytest.approx(measured["mimo_max_gain"], abs=ROUTE_TOLERANCE)
    assert model["band_factor"] == pytest.approx(measured["band_factor"], abs=ROUTE_TOLERANCE)
    assert measured["monotonic"] and measured["mimo_max_gain"] > 0.9  # converges, but slowly at a few Hz
    np.testing.assert_allclose(model["predicted_rms_ratio"][:10], measured["predicted_rms_ratio"][:10], atol=0.02)
    assert (tmp_path / "convergence_map.png").stat().st_size > 10_000


def test_the_controllers_model_without_drive_inertia_is_an_unstable_loop(full_build):
    """ellipse's controller knows the IFL-CAMP rigid bodies only: with the real arm's gains and delays its
    joints 6 and 7 are far too light, and the model route says so instead of giving gains."""
    analysis = analyze(full_build["archive"]["ellipse"], model="controller", routes=("model",))
    found = analysis["routes"]["model"]["figures"]
    assert found["stable"] is False and found["monotonic"] is False and found["mimo_max_gain"] is None
    assert "unstable" in found["why"]


@pytest.mark.parametrize("by_difference", [False, True])
def test_the_model_route_reproduces_the_siso_check_for_uncoupled_joints(by_difference):
    """Constant, diagonal joints J qdd + b qd = u (the SISO check's model): the model route's loop, update and
    estimator give siso.joint_table's figures; the estimate's 0.49 Hz grid and its window's leakage move
    the peaks by up to 0.008."""
    J = np.array([5.05, 6.35, 4.21, 4.20, 1.32, 1.22, 1.20])
    b = np.full(7, 0.5)
    Kp, Kd = np.array([300, 250, 200, 150, 50, 40, 20.0]), np.array([78, 80, 58, 50, 16, 14, 10.0])
    dt, samples, extra, shift, cutoff, gamma = 1e-3, 9800, 2, 4, 10.0, np.full(7, 0.4)
    Ad, Bd = np.zeros((14, 14)), np.zeros((14, 7))
    for j in range(7):
        A, B = siso._zoh(J[j], b[j], dt)
        Ad[np.ix_([j, 7 + j], [j, 7 + j])], Bd[[j, 7 + j], j] = A, B
    loop = Loop(Kp=Kp, Kd=Kd, gamma=gamma, shift=shift, cutoff=cutoff, dt=dt, delays=np.full(samples, extra),
                velocity_by_difference=by_difference)
    pulses = trial_map.excitation(samples, np.ones(7), 1)
    found = responses(np.broadcast_to(Ad, (samples, 14, 14)), np.broadcast_to(Bd, (samples, 14, 7)), loop, pulses)
    f, G = trial_map.frequency_response(pulses, [update for update, _ in found], dt)
    figures = trial_map.figures(f, G, 0.2)
    expected = siso.joint_table(J, b, Kp, Kd, gamma, shift, cutoff, dt, extra, by_difference)
    np.testing.assert_allclose(figures["per_joint_max_gain"], [g for g, _ in expected], atol=0.01)
    np.testing.assert_allclose(figures["per_joint_peak_frequency_hz"], [hz for _, hz in expected], atol=0.5)
    assert figures["mimo_max_gain"] == pytest.approx(max(figures["per_joint_max_gain"]), abs=1e-9)  # uncoupled


def test_the_jittered_delay_never_grows_by_more_than_a_step_and_stays_in_its_range():
    delays = command_delays(2021, 1, 5000, 2, 1)
    assert set(delays[3:]) == {2, 3} and np.all(np.diff(delays) <= 1)
    assert np.array_equal(delays, command_delays(2021, 1, 5000, 2, 1))
    assert not np.array_equal(delays, command_delays(2021, 2, 5000, 2, 1))
    assert np.array_equal(command_delays(1, 1, 50, 3, 0)[3:], np.full(47, 3))


def test_a_bad_set_is_one_line(full_build, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # analyze takes results/<scenario> of the current folder: not the checkout's
    archive = shutil.copy(full_build["archive"]["ellipse"], tmp_path)  # no source beside it: run as it is
    assert main(["analyze", str(archive), "--set", "controller.gamma=fast"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ilc-fmi: error: --set controller.gamma=fast"), err


def test_the_model_route_gives_the_same_numbers_every_time(full_build):
    first, again = (analyze(full_build["archive"]["ideal"], model="plant", routes=("model",)) for _ in range(2))
    figures = [run["routes"]["model"]["figures"] for run in (first, again)]
    for figure in figures:
        figure.pop("seconds")
    assert figures[0] == figures[1]


def test_the_model_route_refuses_a_law_it_does_not_know(full_build, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # as above
    archive = shutil.copy(full_build["archive"]["ideal"], tmp_path)
    assert main(["analyze", str(archive), "--route", "model", "--set", "controller.law=mylaws:Mine"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "knows the law 'pd' only, not law = 'mylaws:Mine'" in err[0], err
