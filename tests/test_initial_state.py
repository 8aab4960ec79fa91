"""The settled start: at rest where the controller holding q_d(0) and the plant's gravity balance."""

import numpy as np
from iiwa import IIWA, dynamics_functions, parameter_vector

from ilc_fmi.scenario.initial_state import settled_start

ROBOT = IIWA
KP = np.array([300.0, 250, 200, 150, 50, 40, 20])
Q_D0 = ROBOT.home + np.radians([0.0, 0.6, 0.0, 0.4, 0.0, 15.0, 0.0])
GRAVITY = dynamics_functions()["generalized_gravity"]


def test_a_perfect_holding_torque_settles_on_the_target():
    p = parameter_vector("drake")
    hold = np.array(GRAVITY(Q_D0, p)).ravel()
    np.testing.assert_allclose(settled_start(Q_D0, hold, KP, p), Q_D0, atol=1e-12)


def test_a_gravity_mismatch_settles_where_gravity_and_the_pd_balance():
    p_plant, p_model = parameter_vector("drake", armature=3.4), parameter_vector("ifl_camp")
    hold = np.array(GRAVITY(Q_D0, p_model)).ravel()
    q = settled_start(Q_D0, hold, KP, p_plant)
    np.testing.assert_allclose(np.array(GRAVITY(q, p_plant)).ravel(), hold + KP * (Q_D0 - q), atol=1e-9)
    error = np.degrees(Q_D0 - q)
    assert 2.0 < abs(error[1]) < 6.0 and 1.0 < abs(error[3]) < 5.0  # joints 2 and 4 hang a few degrees low
    assert abs(error[0]) < 1e-6 and abs(error[2]) < 0.5  # joint 1 carries no gravity


def test_joint_zero_offsets_shift_the_gravity_the_arm_feels():
    p = parameter_vector("drake")
    offset = np.radians([0.0, 10.0, 0.0, 30.0, 0.0, 15.0, 0.0])
    hold = np.array(GRAVITY(Q_D0, p)).ravel()
    q = settled_start(Q_D0, hold, KP, p, offset)
    np.testing.assert_allclose(np.array(GRAVITY(q + offset, p)).ravel(), hold + KP * (Q_D0 - q), atol=1e-9)
    assert np.abs(q - Q_D0).max() > np.radians(1.0)
