"""`ilc-fmi analyze`: the trial-to-trial map of a scenario by the model and through the FMUs, side by side.

Per route: per joint the largest |G_jj| = |Q (1 - gamma z^d T)|_jj over frequency, the largest singular value
of the n x n map and its frequency, whether convergence is monotonic, the per-trial factor in the
reference's own band, and the learning curve the map predicts for the repetitive torque the controller's
model misses. `convergence_map.png` shows the gains against frequency with the line at 1; it goes into a
results folder by the rule of a run's (`results.RunFolder`): locked, in the manifest, never over a user's file
or through a link, replaced atomically.
"""

import tempfile
import time as clock
from pathlib import Path

import numpy as np

from ..arm.dynamics import dynamics_functions
from ..laws.user_law import SHIPPED as SHIPPED_LAW
from ..run.results import ANALYSIS_PLOT
from ..scenario.initial_state import nominal_parameter_vector, parameter_value, plant_parameter_vector
from ..scenario.law_settings import check_law_settings
from ..scenario.law_trust import check_scenario_law
from ..scenario.overrides import apply_overrides
from ..scenario.scenario import load_scenario
from ..scenario.scenario_source import REFERENCE
from ..scenario.ssp import ScenarioError
from ..task.reference_file import read_reference
from . import trial_map
from .linearised import UnstableLoop, model_responses
from .loop import scenario_loop
from .measured import TRIAL, UNQUANTISED, measured_responses

MODELS = ("controller", "plant")
ROUTES = ("model", "measured")
EXCITATION_SEED = 24


def _torque_mismatch(arm, reference, p_plant, p_nominal):
    """(N, n) the repetitive torque the controller's model misses along the reference: rnea(plant) - rnea(nominal)."""
    n = len(reference.q_d)
    rnea = dynamics_functions(arm)["rnea"].map(n)
    motion = (reference.q_d.T, reference.qd_d.T, reference.qdd_d.T)
    return np.array(rnea(*motion, np.tile(p_plant[:, None], (1, n)))
                    - rnea(*motion, np.tile(p_nominal[:, None], (1, n)))).T


def analyze(archive, overrides=None, model="plant", routes=ROUTES, echo=lambda line: None, trusted_laws=()):
    """The figures of each route ({route: {...}}) and what they were computed from; the measured route runs a
    law that is not shipped only when its module is in `trusted_laws` or ILC_FMI_TRUSTED_LAWS (`law_trust`)."""
    from ..run.simulate import _check_time_grid

    if model not in MODELS:
        raise ScenarioError(f"--model {model}: choose one of {', '.join(MODELS)}")
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-analyze-") as work:
        scenario = load_scenario(archive, work)
        overrides = dict(UNQUANTISED, **(overrides or {}))
        apply_overrides(scenario, overrides)
        law = parameter_value(scenario.units["controller"], "law")
        if law != SHIPPED_LAW and "model" in routes:
            if routes == ("model",):
                raise ScenarioError(f"{archive}: the model route knows the law {SHIPPED_LAW!r} only, not "
                                    f"law = {law!r}; the measured route (--route measured) runs any law")
            echo(f"law = {law!r}: the model route knows the law {SHIPPED_LAW!r} only; measured route alone")
            routes = tuple(route for route in routes if route != "model")
        check_scenario_law(scenario, trusted_laws)
        reference_path = scenario.root / REFERENCE
        reference = _check_time_grid(scenario, read_reference(reference_path, scenario.arm.n), archive)
        check_law_settings(scenario, reference, archive)
        loop = scenario_loop(scenario, reference.dt, len(reference), TRIAL)
        arm = scenario.arm
        p_plant = plant_parameter_vector(scenario.units["plant"], arm)
        p_nominal = nominal_parameter_vector(scenario.units["controller"], arm)
        pulses = trial_map.excitation(len(reference), trial_map.EXCITATION_SCALE * arm.tau_max,
                                      EXCITATION_SEED)
        band = trial_map.reference_band(reference.q_d, reference.dt)
        mismatch = _torque_mismatch(arm, reference, p_plant, p_nominal)
        found = {}
        for route in routes:
            started = clock.perf_counter()
            try:
                if route == "model":
                    echo(f"model: the {model}'s model linearised along the reference ...")
                    p = p_plant if model == "plant" else p_nominal
                    responses = model_responses(arm, reference, p, loop, pulses)
                else:
                    responses = measured_responses(scenario, reference, reference_path, pulses, echo)
            except UnstableLoop as err:
                found[route] = {"figures": dict(trial_map.unstable_figures(loop.joints, band), why=str(err),
                                                seconds=clock.perf_counter() - started), "curves": None}
                continue
            f, G = trial_map.frequency_response(pulses, [update for update, _ in responses], reference.dt)
            figures = trial_map.figures(f, G, band)
            figures["predicted_rms_ratio"] = trial_map.predicted_curve(f, G, mismatch)
            figures["seconds"] = clock.perf_counter() - started
            found[route] = {"figures": figures, "curves": trial_map.gain_curves(f, G)}
    return {"scenario": Path(archive).stem, "model": model, "overrides": overrides, "routes": found}


def as_json(analysis):
    """The JSON-ready part: the figures of each route."""
    return {"scenario": analysis["scenario"], "linearised_model": analysis["model"], "overrides": analysis["overrides"],
            **{route: found["figures"] for route, found in analysis["routes"].items()}}


def table(analysis):
    """The figures of each route as text."""
    routes = analysis["routes"]
    n = len(next(iter(routes.values()))["figures"]["per_joint_max_gain"])
    label = {"model": f"model ({analysis['model']})", "measured": "measured (FMUs)"}
    lines = [f"{analysis['scenario']}: the trial-to-trial map Q (1 - gamma z^d T), largest over frequency",
             f"{'route':<20}" + "".join(f"{'j' + str(i + 1):>7}" for i in range(n))
             + f"{'MIMO':>8}{'at Hz':>7}  monotonic  in band  s"]
    for route, found in routes.items():
        fig = found["figures"]
        if not fig["stable"]:
            lines.append(f"{label[route]:<20}{fig['why']}: not monotonic, no learning curve")
            continue
        lines.append(f"{label[route]:<20}" + "".join(f"{g:7.3f}" for g in fig["per_joint_max_gain"])
                     + f"{fig['mimo_max_gain']:8.3f}{fig['peak_frequency_hz']:7.2f}  "
                     f"{'yes' if fig['monotonic'] else 'NO':<9}  {fig['band_factor']:7.3f}  {fig['seconds']:.1f}")
    fig = next(iter(routes.values()))["figures"]
    lines.append(f"in band: the largest singular value up to {fig['band_hz']:.2f} Hz, where the reference's "
                 f"motion holds {100 * trial_map.BAND_ENERGY:g} % of its energy: the error there shrinks by "
                 "that factor per trial or faster")
    shown = (1, 3, 5, 10, 20)
    lines.append("predicted RMS of the learned torque's error, relative to trial 0, in trials "
                 + ", ".join(str(k) for k in shown) + ":")
    for route, found in routes.items():
        curve = found["figures"]["predicted_rms_ratio"]
        if curve is None:
            continue
        lines.append(f"{label[route]:<20}" + "".join(f"{curve[k]:8.3f}" for k in shown if k < len(curve)))
    return "\n".join(lines)


def plot(analysis, folder, archive):
    """convergence_map.png in `folder` (a results.RunFolder, taken): |G_jj| per joint and the largest singular value
    against frequency. A folder without a manifest gets one naming `archive`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    routes = analysis["routes"]
    n = len(next(iter(routes.values()))["figures"]["per_joint_max_gain"])
    fig, axes = plt.subplots((n + 2) // 2, 2, figsize=(11, 11), sharex=True)
    style = {"model": ("C1", "--", f"model ({analysis['model']})"), "measured": ("C0", "-", "measured (FMUs)")}
    for panel, ax in enumerate(axes.flat):
        for route, found in routes.items():
            if found["curves"] is None:
                continue
            f, diagonal, sigma = found["curves"]
            colour, line, label = style[route]
            ax.semilogx(f, diagonal[:, panel] if panel < n else sigma, color=colour, linestyle=line, label=label)
        ax.axhline(1.0, color="k", linewidth=0.8)
        ax.set_title(f"joint {panel + 1}: |Q (1 - gamma z^d T)|" if panel < n else "MIMO: largest singular value")
        ax.grid(True, which="both", alpha=0.3)
    unstable = [style[route][2] for route, found in routes.items() if found["curves"] is None]
    if unstable:
        axes.flat[0].text(0.5, 0.5, f"{', '.join(unstable)}: an unstable loop", transform=axes.flat[0].transAxes,
                          ha="center")
    if len(unstable) < len(routes):
        axes.flat[0].legend()
    for ax in axes[-1]:
        ax.set_xlabel("frequency (Hz)")
    fig.suptitle(f"{analysis['scenario']}: the trial-to-trial map (below 1: the error shrinks in every trial)")
    fig.tight_layout()
    try:
        folder.add(archive, ANALYSIS_PLOT, lambda stream: fig.savefig(stream, format="png", dpi=110))
    finally:
        plt.close(fig)
    return folder.path / ANALYSIS_PLOT
