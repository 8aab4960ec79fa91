"""The generated C of the native controller's norm-optimal law (fmu_src/controller/norm_optimal.c): the Jacobians
of the nominal inverse dynamics that `ilc_fmi.analysis.linearised` linearises the arm with, as CasADi C code."""

import casadi as ca

from ...arm.jacobians import rnea_jacobians
from ..codegen import generate_code

# Its own prefix: the CasADi runtime functions of each generated file are named after it.
JACOBIANS_BASENAME = "ilc_controller_lin_jacobians"


def jacobians_code(arm) -> dict[str, str]:
    """ilc_controller_lin_jacobians(q, qd, qdd, p) -> (dtau_dq, dtau_dqd, M) of `arm`, each dense, column by
    column."""
    jacobians = rnea_jacobians(arm)
    inputs = jacobians.sx_in()
    outputs = [ca.densify(x) for x in jacobians.call(inputs)]
    function = ca.Function(JACOBIANS_BASENAME, inputs, outputs, jacobians.name_in(), jacobians.name_out())
    return generate_code(function, JACOBIANS_BASENAME, "ilc_controller_lin_")
