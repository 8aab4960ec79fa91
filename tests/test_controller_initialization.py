"""Both controller FMUs compute their outputs in initialization mode, as their model descriptions declare
(initial="calculated", initial unknowns): a host that reads tau there gets sample 0 of the inputs and parameters
set so far, the torque the first step at t = 0 gives, and never 0."""

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from iiwa import dynamics_functions
from test_native_controller import Controller

from ilc_fmi.task.reference_file import read_reference

OUTPUTS = ("tau", "tau_id", "tau_fb", "tau_ilc", "e")


@pytest.fixture(params=["python", "native"])
def fmu(request, controller_fmu, native_controller_fmu):
    return controller_fmu if request.param == "python" else native_controller_fmu


def _outputs(c):
    return {stem: np.array(c.fmu.getReal(c.joints(stem))) for stem in OUTPUTS}


def _nominal_tau_id(c, ref, changed=None):
    """rnea(q_d(0), qd_d(0), qdd_d(0)) with the controller's nominal.* start values but `changed` (vr -> value)."""
    changed = changed or {}
    nominal = [v for v in c.description.modelVariables if v.name.startswith("nominal.")]
    p = np.array([changed.get(v.valueReference, float(v.start)) for v in nominal])
    return np.array(dynamics_functions()["rnea"](ref.q_d[0], ref.qd_d[0], ref.qdd_d[0], p)).ravel()


def test_outputs_in_initialization_mode_are_sample_0_of_the_inputs(fmu, controller_reference):
    ref = read_reference(controller_reference)
    c = Controller(fmu)
    try:
        c.start({})
        q = ref.q_d[0] + 0.01 * np.arange(1, 8)  # off the reference: tau_fb is not 0 either
        qd = ref.qd_d[0] - 0.02
        c.fmu.setReal(c.joints("q") + c.joints("qd"), list(q) + list(qd))
        during = _outputs(c)
        tau_id = _nominal_tau_id(c, ref)
        assert abs(tau_id[1]) > 10.0  # gravity on joint 2: far from the 0 of an output not computed
        np.testing.assert_allclose(during["tau_id"], tau_id, rtol=1e-12, atol=1e-9)
        Kp, Kd = (np.array(c.fmu.getReal(c.joints(stem))) for stem in ("Kp", "Kd"))
        np.testing.assert_allclose(during["e"], ref.q_d[0] - q, atol=1e-15)
        np.testing.assert_allclose(during["tau_fb"], Kp * (ref.q_d[0] - q) + Kd * (ref.qd_d[0] - qd), rtol=1e-12)
        assert np.all(np.abs(during["tau_fb"]) > 1e-3)
        np.testing.assert_array_equal(during["tau"], during["tau_id"] + during["tau_fb"] + during["tau_ilc"])
        c.fmu.exitInitializationMode()
        after_exit = _outputs(c)
        c.fmu.doStep(0.0, ref.dt)
        first_step = _outputs(c)
        for stem in OUTPUTS:
            np.testing.assert_array_equal(during[stem], after_exit[stem], err_msg=stem)
            np.testing.assert_array_equal(during[stem], first_step[stem], err_msg=stem)
    finally:
        c.free()


def test_with_nothing_set_initialization_outputs_command_tau_id_0(fmu, controller_reference):
    """The inputs' start values are the reference's first sample: e = 0 and tau = tau_id(0)."""
    ref = read_reference(controller_reference)
    c = Controller(fmu)
    try:
        c.start({})
        during = _outputs(c)
        np.testing.assert_allclose(during["tau"], _nominal_tau_id(c, ref), rtol=1e-12, atol=1e-9)
        assert not during["e"].any() and not during["tau_fb"].any()
    finally:
        c.free()


def test_a_parameter_set_after_a_read_in_initialization_mode_counts(fmu, controller_reference):
    ref = read_reference(controller_reference)
    c = Controller(fmu)
    try:
        c.start({})
        c.fmu.setReal(c.joints("q"), list(ref.q_d[0] + 0.01))
        before = _outputs(c)
        mass_2 = c.vr["nominal.mass[2]"]
        c.set({"Kp[1]": 2 * c.fmu.getReal([c.vr["Kp[1]"]])[0], "nominal.mass[2]": 7.0})
        after = _outputs(c)
        np.testing.assert_allclose(after["tau_fb"][0], 2 * before["tau_fb"][0], rtol=1e-12)
        np.testing.assert_allclose(after["tau_id"], _nominal_tau_id(c, ref, {mass_2: 7.0}), rtol=1e-12, atol=1e-9)
        assert not np.allclose(after["tau_id"], before["tau_id"])
        c.fmu.exitInitializationMode()
        np.testing.assert_array_equal(_outputs(c)["tau"], after["tau"])
    finally:
        c.free()


def test_a_bad_parameter_is_refused_when_an_output_is_read_in_initialization_mode(fmu):
    c = Controller(fmu)
    try:
        c.start({"Kp[3]": -5.0})
        with pytest.raises(FMICallException, match="fmi2GetReal"):
            c.fmu.getReal(c.joints("tau"))
        assert "Kp[3] = -5.0 must be finite and non-negative" in c.message()
    finally:
        c.free()
