"""A scenario source's own reference: its [reference] table -> the ellipse lap's q_d, qd_d, qdd_d on its arm.

    [reference]  start_posture_deg = [n values]      where the lap starts (the arm's home posture)
                 semi_axis_x = 0.105                 m, radial
                 semi_axis_y = 0.055                 m, lateral
                 direction = -1                      -1: the lap first moves inwards, +1 outwards

Without a [reference] table a scenario runs its arm's default reference (ilc_fmi.task.reference). The lap is solved
by `ellipse_task` (its timing, plane and IK rule); the build refuses a lap the IK cannot follow or that
leaves the arm's position limits.
"""

import numpy as np

from ..task.arm_view import UnknownArm, arm_view
from ..task.ellipse_task import EllipseTask, IKError, limit_figures, task_reference
from .ssp import ScenarioError

KEYS = ("start_posture_deg", "semi_axis_x", "semi_axis_y", "direction")


def _finite_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)


def read_task(spec, arm, where):
    """(arm view, EllipseTask) of a source with a [reference] table on `arm` (an ilc_fmi.arm Arm), or None."""
    table = spec.get("reference")
    if table is None:
        return None
    where = f"{where}: [reference]"
    unknown = sorted(set(table) - set(KEYS))
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown}; known: {', '.join(KEYS)}")
    missing = [key for key in KEYS if key not in table]
    if missing:
        raise ScenarioError(f"{where}: needs {', '.join(missing)}")
    try:
        arm = arm_view(arm)
    except UnknownArm as err:
        raise ScenarioError(f"{where}: {err}") from None
    posture = table["start_posture_deg"]
    if not (isinstance(posture, list) and len(posture) == arm.n and all(_finite_number(v) for v in posture)):
        raise ScenarioError(f"{where}.start_posture_deg: needs a list of {arm.n} finite numbers (one per joint of "
                            f"the {arm.name}), has {posture!r}")
    for key in ("semi_axis_x", "semi_axis_y"):
        if not (_finite_number(table[key]) and 0.0 < table[key] <= 1.0):
            raise ScenarioError(f"{where}.{key}: needs a length in m, above 0 and at most 1, has {table[key]!r}")
    if table["direction"] not in (-1, 1) or isinstance(table["direction"], bool):
        raise ScenarioError(f"{where}.direction: needs -1 or 1, has {table['direction']!r}")
    task = EllipseTask(tuple(float(v) for v in posture), float(table["semi_axis_x"]), float(table["semi_axis_y"]),
                       int(table["direction"]))
    return arm, task


def solve_task(arm, task, where):
    """The task's reference; ScenarioError (one line) when the IK fails or the lap leaves the position limits."""
    try:
        reference = task_reference(arm, task)
    except IKError as err:
        raise ScenarioError(f"{where}: [reference]: {err}") from None
    distance = limit_figures(arm, reference)[0]
    if np.any(distance < 0.0):
        j = int(np.argmin(distance))
        raise ScenarioError(f"{where}: [reference]: the lap takes joint {j + 1} {-distance[j]:.3g} deg past its "
                            "position limit")
    return reference
