"""`ilc-fmi analyze SCENARIO --robust`: the trial-to-trial map over a set of plants around the scenario's.

The controller stays as the scenario has it; the real arm it meets varies. Each plant of the set is the
scenario's plant with one change, made as `--set` values (`ilc_fmi.scenario.overrides`), so every variant is checked
as a user's value is; `--set` values apply to every plant, so a set around another plant (a heavier
payload, a longer delay) is `--robust --set plant.payload_mass=5`. The default set (`default_plants`):

    payload_mass 0 and 5 kg (at the scenario's payload position), friction (damping and Coulomb) x0.8
    and x1.2, input_delay 2, 3 and 4 communication steps, and each other inertial set of the arm's data.

A variant that changes nothing (input_delay = 2 where the scenario has 2) is left out. Each plant goes
through the model route (the plant's model linearised along the reference, 3-6 s each); the worst is
the plant with the largest singular value of the map, an unstable loop being worse than any gain. The
measured route, through the FMUs, can confirm the worst plant alone.
"""

import tempfile
import time as clock
from dataclasses import dataclass, field

import numpy as np

from ..arm.parameters import link_values
from ..scenario.initial_state import joint_vector, parameter_value
from ..scenario.overrides import apply_overrides
from ..scenario.scenario import load_scenario
from . import analyze as single

PAYLOADS = (0.0, 5.0)  # kg
FRICTION_SCALES = (0.8, 1.2)  # of damping and Coulomb friction together
INPUT_DELAYS = (2, 3, 4)  # communication steps
NOMINAL = "scenario's plant"


@dataclass(frozen=True)
class Plant:
    """One plant of the set: its name, what differs from the scenario's (for the reader), and the --set values
    that make it."""

    name: str
    differs: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)


def _vector_text(values):
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def default_plants(arm, plant):
    """[Plant] of the default set around a loaded scenario's plant unit, without the variants that would
    change nothing."""
    payload = float(parameter_value(plant, "payload_mass"))
    damping, coulomb = joint_vector(plant, "damping"), joint_vector(plant, "coulomb")
    delay = int(parameter_value(plant, "input_delay"))
    plants = [Plant(f"payload_mass={mass:g}", {"plant.payload_mass": mass}, {"plant.payload_mass": repr(mass)})
              for mass in PAYLOADS if mass != payload]
    if np.any(damping) or np.any(coulomb):
        plants += [Plant(f"friction x{scale:g}", {"friction_scale": scale},
                         {"plant.damping": _vector_text(scale * damping),
                          "plant.coulomb": _vector_text(scale * coulomb)})
                   for scale in FRICTION_SCALES]
    plants += [Plant(f"input_delay={steps}", {"plant.input_delay": steps}, {"plant.input_delay": str(steps)})
               for steps in INPUT_DELAYS if steps != delay]
    for name in sorted(arm.inertial_sets):
        values = {f"plant.{key}": value for key, value in link_values(arm, name).items()}
        if any(float(parameter_value(plant, key.partition(".")[2])) != value for key, value in values.items()):
            plants.append(Plant(f"inertial_set={name}", {"plant.inertial_set": name},
                                {key: repr(value) for key, value in values.items()}))
    return plants


def _arm_and_plant_unit(archive, overrides):
    """The arm and the plant unit of the scenario with the user's --set values, to build the set around."""
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-robust-") as work:
        scenario = load_scenario(archive, work)
        apply_overrides(scenario, overrides)
        return scenario.arm, scenario.units["plant"]


def _gain_order(row):
    """Sort key: an unstable loop above every gain."""
    return np.inf if row["mimo_max_gain"] is None else row["mimo_max_gain"]


def robust(archive, overrides=None, plants=None, measured_worst=False, echo=lambda line: None):
    """The model route's figures for the scenario's plant and each plant of the set ({"robust": [...],
    "worst": {...}}); `plants` ([Plant]) replaces the default set; "worst_analysis" is `analyze`'s result
    for the worst plant, by both routes with measured_worst."""
    overrides = dict(overrides or {})
    started = clock.perf_counter()
    if plants is None:
        plants = default_plants(*_arm_and_plant_unit(archive, overrides))
    plants = [Plant(NOMINAL)] + list(plants)
    rows, analyses = [], {}
    for plant in plants:
        echo(f"robust: {plant.name} ...")
        analysis = single.analyze(archive, {**overrides, **plant.overrides}, model="plant", routes=("model",))
        figures = analysis["routes"]["model"]["figures"]
        rows.append({"name": plant.name, "differs": plant.differs,
                     **{key: figures[key] for key in ("stable", "mimo_max_gain", "peak_frequency_hz", "monotonic",
                                                      "per_joint_max_gain", "band_factor", "seconds")}})
        if "why" in figures:
            rows[-1]["why"] = figures["why"]
        analyses[plant.name] = analysis
    worst = max(rows, key=_gain_order)
    found = {"scenario": analyses[NOMINAL]["scenario"], "overrides": overrides, "robust": rows,
             "worst": {"name": worst["name"], "mimo_max_gain": worst["mimo_max_gain"], "stable": worst["stable"],
                       "monotonic": worst["monotonic"]},
             "seconds": clock.perf_counter() - started}
    found["worst_analysis"] = analyses[worst["name"]]
    if measured_worst and not worst["stable"]:
        echo(f"robust: {worst['name']} is an unstable loop: no trials through the FMUs")
    elif measured_worst:
        plant = next(plant for plant in plants if plant.name == worst["name"])
        echo(f"robust: {plant.name} through the FMUs ...")
        found["worst_analysis"] = single.analyze(archive, {**overrides, **plant.overrides}, model="plant", echo=echo)
    found["worst_analysis"]["scenario"] += f" ({worst['name']})"
    return found


def as_json(found):
    """The JSON-ready part: every plant's figures, the worst, and the measured route's for it when run."""
    result = {key: found[key] for key in ("scenario", "overrides", "robust", "seconds")}
    result["worst"] = dict(found["worst"])
    measured = found["worst_analysis"]["routes"].get("measured")
    if measured is not None:
        result["worst"]["measured"] = measured["figures"]
    return result


def table(found):
    """One line per plant, the worst marked."""
    lines = [f"{found['scenario']}: the trial-to-trial map (model route) over {len(found['robust'])} plants",
             f"   {'plant':<24}{'MIMO max':>9}{'at Hz':>7}  monotonic  {'in band':>7}  s"]
    for row in found["robust"]:
        mark = "*" if row["name"] == found["worst"]["name"] else " "
        if not row["stable"]:
            lines.append(f" {mark} {row['name']:<24}{row['why']}: not monotonic")
            continue
        lines.append(f" {mark} {row['name']:<24}{row['mimo_max_gain']:9.3f}{row['peak_frequency_hz']:7.2f}  "
                     f"{'yes' if row['monotonic'] else 'NO':<9}  {row['band_factor']:7.3f}  {row['seconds']:.1f}")
    worst = found["worst"]
    gain = "an unstable loop" if not worst["stable"] else f"MIMO max gain {worst['mimo_max_gain']:.3f}"
    lines.append(f"* worst: {worst['name']}, {gain}; {len(found['robust'])} plants in {found['seconds']:.0f} s")
    measured = found["worst_analysis"]["routes"].get("measured")
    if measured is not None:
        fig = measured["figures"]
        lines.append(f"  measured through the FMUs for {worst['name']}: " + (
            f"MIMO max gain {fig['mimo_max_gain']:.3f} at {fig['peak_frequency_hz']:.2f} Hz, "
            f"{'monotonic' if fig['monotonic'] else 'NOT monotonic'}" if fig["stable"] else f"{fig['why']}"))
    return "\n".join(lines)
