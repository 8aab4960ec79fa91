"""Controller settings with which the scenario's learning law cannot work, refused before trial 0.

The controller FMUs refuse them too, but only once a trial has started them, and a bad Q-filter cutoff or
norm-optimal weight shows only when the first trial ends. `simulate` and `analyze` check the settings they
will run with (the archive's and `--set`'s, on the trial's grid) first, in one line naming the setting.
"""

from ..laws import law, norm_optimal
from .initial_state import joint_vector, parameter_value
from .ssp import ScenarioError


def check_law_settings(scenario, reference, where):
    """Raise ScenarioError (naming `where` and the setting) unless the controller's law can learn with the
    scenario's settings on `reference`, the reference on the trial's grid."""
    controller = scenario.units["controller"]
    try:
        if "q_filter_cutoff" in controller.variables:
            cutoff = float(parameter_value(controller, "q_filter_cutoff"))
            law.check_q_filter(cutoff, reference.dt, len(reference.time))
        if "law" in controller.variables and parameter_value(controller, "law") == norm_optimal.NAME:
            norm_optimal.check_weights(*(joint_vector(controller, stem)
                                         for stem in ("Kp", "norm_optimal_qe", "norm_optimal_r")))
    except ValueError as err:
        raise ScenarioError(f"{where}: controller.{err}") from None
