"""A trial as a hand-written Python loop, no FMUs: the speed peer of the co-simulation.

The same control law (the controller's `law.Trial`: inverse dynamics + PD + ILC, the sample
computed from q(t_n) applied over the next interval) and the same integration (RK4 with the
plant's default 4 sub-steps per sample) on Pinocchio's aba: the plant of `common.trial_plant` (for the iiwa
the ellipse's plant without Coulomb friction and platform), the arm's default set as the nominal model
(the iiwa's: Drake), the gains of `common.trial_gains`. A peer for speed, not for numbers.
"""

import numpy as np
import pinocchio as pin

from ilc_fmi.arm import load_arm
from ilc_fmi.arm.parameters import parameter_vector
from ilc_fmi.laws import law

from .common import pinocchio_model, trial_gains, trial_plant

SUBSTEPS = 4


def run_trial(reference, arm="iiwa14"):
    arm = load_arm(arm)
    plant_values = trial_plant(arm)
    plant = pinocchio_model(parameter_vector(arm, plant_values["inertial_set"], armature=plant_values["armature"],
                                             damping=plant_values["damping"]), arm)
    nominal = pinocchio_model(parameter_vector(arm), arm)
    damping = np.asarray(plant_values["damping"])
    plant_data, nominal_data = plant.createData(), nominal.createData()
    q_d, qd_d, qdd_d = reference.q_d, reference.qd_d, reference.qdd_d
    tau_id = np.array([pin.rnea(nominal, nominal_data, *row) for row in zip(q_d, qd_d, qdd_d)])
    Kp, Kd = trial_gains(arm)
    gains = law.Gains(Kp=np.array(Kp), Kd=np.array(Kd), gamma=law.DEFAULT_GAMMA)
    trial = law.Trial(q_d, qd_d, tau_id, np.zeros_like(tau_id), gains, reference.dt)

    def acceleration(q, qd, tau):
        return pin.aba(plant, plant_data, q, qd, tau - damping * qd)

    h = reference.dt / SUBSTEPS
    q, qd = q_d[0].copy(), qd_d[0].copy()
    applied = trial.sample(0, q, qd).tau
    for n in range(len(trial) - 1):
        computed = trial.sample(n, q, qd).tau
        for _ in range(SUBSTEPS):
            k1v, k1a = qd, acceleration(q, qd, applied)
            k2v = qd + 0.5 * h * k1a
            k2a = acceleration(q + 0.5 * h * k1v, k2v, applied)
            k3v = qd + 0.5 * h * k2a
            k3a = acceleration(q + 0.5 * h * k2v, k3v, applied)
            k4v = qd + h * k3a
            k4a = acceleration(q + h * k3v, k4v, applied)
            q = q + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
            qd = qd + h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
        applied = computed
    trial.sample(len(trial) - 1, q, qd)
    return q, trial.next_tau_ilc()
