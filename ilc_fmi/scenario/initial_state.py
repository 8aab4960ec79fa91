"""The settled start: where the arm rests when the controller holds the reference's first sample.

Before a trial the real arm stands still under its controller, which holds q_d(0) with the
torque it will start the trial with (tau_ilc[0] included): at rest (qd = 0, no friction torque)

    G_plant(q + q_offset) = tau_ilc[0] + tau_id[0] + Kp (q_d(0) - q) + Kd qd_d(0)

Its solution q is where every trial starts, with qd = 0. With a perfect model (or once learning has
found the holding torque) that is q_d(0) itself; with a gravity mismatch it is off by about
Kp^-1 (G_plant - G_nominal), the same each trial for the same tau_ilc[0], and it moves towards
q_d(0) as tau_ilc[0] learns. Solved by Newton's method on the plant's gravity (CasADi) with its
nominal gravity vector: the platform's tilt and motion are disturbances of the trial, not of the
start.
"""

from functools import cache

import casadi as ca
import numpy as np

from ..arm import DEFAULT_ARM, load_arm
from ..arm.dynamics import dynamics_functions
from ..arm.parameters import layout


@cache
def _gravity_and_jacobian(arm):
    q, p = ca.SX.sym("q", arm.n), ca.SX.sym("p", layout(arm).size)
    g = dynamics_functions(arm)["generalized_gravity"](q, p)
    return ca.Function("g_and_dg", [q, p], [g, ca.jacobian(g, q)])


def settled_start(q_target, hold_torque, Kp, p_plant, q_offset=None, tol=1e-12, iterations=50, arm=DEFAULT_ARM):
    """The rest position q of `arm` with G(q + q_offset) = hold_torque + Kp (q_target - q), rad."""
    arm = load_arm(arm)
    f = _gravity_and_jacobian(arm)
    q_offset = np.zeros(arm.n) if q_offset is None else np.asarray(q_offset, dtype=float)
    Kp = np.asarray(Kp, dtype=float)
    q = np.array(q_target, dtype=float)
    for _ in range(iterations):
        g, dg = (np.array(v) for v in f(q + q_offset, p_plant))
        residual = g.ravel() - hold_torque - Kp * (q_target - q)
        step = np.linalg.solve(dg + np.diag(Kp), residual)
        q = q - step
        if np.abs(step).max() < tol:
            return q
    raise RuntimeError(f"the settled start did not converge (last step {np.abs(step).max():.3g} rad)")


def parameter_value(unit, name):
    """A loaded unit's parameter: the value the scenario sets, else the FMU's start value (as given)."""
    return unit.parameters.get(name, unit.variables[name].start)


def plant_parameter_vector(unit, arm):
    """The plant's physical parameter vector p of `arm` from a scenario unit."""
    return np.array([float(parameter_value(unit, p.name)) for p in layout(arm).parameters])


def nominal_parameter_vector(unit, arm):
    """The controller's nominal parameter vector of `arm` from a scenario unit."""
    return np.array([float(parameter_value(unit, f"nominal.{p.name}")) for p in layout(arm).parameters])


def joint_vector(unit, stem):
    """The vector parameter `stem[1]`, `stem[2]`, ... of a unit, as long as its FMU has it."""
    values, i = [], 1
    while f"{stem}[{i}]" in unit.variables:
        values.append(float(parameter_value(unit, f"{stem}[{i}]")))
        i += 1
    return np.array(values)


def scenario_settled_start(scenario, reference, tau_ilc0):
    """q0 of a trial of `scenario` that starts settled, for the learned torque tau_ilc0 at sample 0."""
    plant, controller, arm = scenario.units["plant"], scenario.units["controller"], scenario.arm
    rnea = dynamics_functions(arm)["rnea"]
    tau_id0 = np.array(rnea(reference.q_d[0], reference.qd_d[0], reference.qdd_d[0],
                            nominal_parameter_vector(controller, arm))).ravel()
    Kp, Kd = joint_vector(controller, "Kp"), joint_vector(controller, "Kd")
    hold = tau_ilc0 + tau_id0 + Kd * reference.qd_d[0]
    return settled_start(reference.q_d[0], hold, Kp, plant_parameter_vector(plant, arm),
                         joint_vector(plant, "q_offset"), arm=arm)


def trial_start(scenario, reference, memory_in):
    """The plant's q0, qd0 for a trial of a scenario that starts settled, as FMU parameters; None when the
    scenario starts where its archive says. `memory_in`: the trial's learning memory ("" in trial 0)."""
    if scenario.trials.start != "settled":
        return None
    tau_ilc0 = np.load(memory_in)[0] if memory_in else np.zeros(scenario.arm.n)
    return at_rest(scenario_settled_start(scenario, reference, tau_ilc0))


def at_rest(q0):
    """The plant's start at rest on q0 (rad), as FMU parameters."""
    return {**{f"q0[{i + 1}]": float(v) for i, v in enumerate(q0)}, **{f"qd0[{i + 1}]": 0.0 for i in range(len(q0))}}
