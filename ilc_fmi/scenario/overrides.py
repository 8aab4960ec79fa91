"""`--set NAME=VALUE`: values over a scenario archive's, checked as the archive's are.

Names are those `ilc-fmi show` lists: `plant.<parameter>`, `controller.<parameter>` (a vector
element as `controller.Kp[2]`, or the whole vector as `controller.Kp=[...7 values]`) and
`trials.<setting>` (count, seed, stop_max_error_deg, floor, paper_table_iii). `plant.seed` is the
trial seed (`trials.seed`): it seeds the plant's disturbance, and the two must agree. Parameters
the master sets for each trial (`trial`, the reference and the learning memories) can't be set.
"""

from ..text.suggest import did_you_mean
from .scenario import check_value
from .ssp import ScenarioError, parse_value

SET_BY_THE_MASTER = {"trial", "reference", "memory_in", "memory_out"}
SETTABLE_TRIAL_SETTINGS = ("count", "seed", "stop_max_error_deg", "floor", "paper_table_iii")


def parse_overrides(items):
    """{name: text} from `NAME=VALUE` strings; the last of repeated names wins."""
    overrides = {}
    for item in items:
        name, equals, value = item.partition("=")
        if not equals or not name.strip():
            raise ScenarioError(f"--set {item}: expected NAME=VALUE, e.g. controller.gamma=0.8")
        overrides[name.strip()] = value.strip()
    return overrides


def apply_overrides(scenario, overrides):
    """Set `overrides` ({name: text}) on the loaded scenario; return them as typed values {name: value}."""
    applied = {}
    for name, text in overrides.items():
        where = f"--set {name}={text}"
        role, dot, key = name.partition(".")
        if not dot or role not in ("plant", "controller", "trials"):
            raise ScenarioError(f"{where}: names start with plant., controller. or trials. (see ilc-fmi show)")
        if role == "trials" or (role, key) == ("plant", "seed"):
            applied[f"trials.{'seed' if role == 'plant' else key}"] = _set_trial_setting(
                scenario, "seed" if role == "plant" else key, text, where)
            continue
        unit = scenario.units[role]
        if key in SET_BY_THE_MASTER:
            raise ScenarioError(f"{where}: {key!r} is set by ilc-fmi for each trial")
        for element, element_text in _elements(unit, key, text, where):
            variable = unit.variables.get(element)
            if variable is None:
                settable = [n for n, v in unit.variables.items() if v.causality == "parameter"]
                hint = did_you_mean(element, settable) or " (see ilc-fmi show)"
                raise ScenarioError(f"{where}: {unit.fmu.name} has no parameter {element!r}{hint}")
            value = parse_value(variable.type, element_text, where)
            check_value(unit.variables, unit.fmu.name, element, variable.type, value, where)
            unit.parameters[element] = value
            applied[f"{role}.{element}"] = value
    return applied


def _elements(unit, key, text, where):
    """(variable name, text) pairs: one, or one per element for a vector written as [v1, ..., vn]."""
    if not text.startswith("["):
        return [(key, text)]
    if f"{key}[1]" not in unit.variables:
        raise ScenarioError(f"{where}: {key!r} is not a vector parameter of {unit.fmu.name}")
    inner = text[1:-1] if text.endswith("]") else text
    items = [t.strip() for t in inner.split(",")]
    count = sum(1 for i in range(1, 100) if f"{key}[{i}]" in unit.variables)
    if not text.endswith("]") or "[" in inner or "]" in inner or len(items) != count:
        raise ScenarioError(f"{where}: a vector needs [{count} values], has {text!r}")
    return [(f"{key}[{i + 1}]", item) for i, item in enumerate(items)]


def _set_trial_setting(scenario, key, text, where):
    if key not in SETTABLE_TRIAL_SETTINGS:
        raise ScenarioError(f"{where}: trial settings are {', '.join(SETTABLE_TRIAL_SETTINGS)}")
    kind = {"count": "Integer", "seed": "Integer", "stop_max_error_deg": "Real", "floor": "Boolean",
            "paper_table_iii": "Boolean"}[key]
    value = parse_value(kind, text, where)
    previous = getattr(scenario.trials, key)
    setattr(scenario.trials, key, value)
    try:
        scenario.trials.check(where)
    except ScenarioError:
        setattr(scenario.trials, key, previous)
        raise
    if key == "seed" and "seed" in scenario.units["plant"].variables:
        scenario.units["plant"].parameters["seed"] = value
    return value
