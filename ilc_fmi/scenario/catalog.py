"""What scenarios there are, and what is in one: `ilc-fmi scenarios` and `ilc-fmi show`.

A scenario is named on the command line by a path (`scenarios/ellipse.ssp`, `mine.toml`) or by
a name: `mine` is `./mine.toml` or `./mine.ssp` when one is there, else the shipped
`scenarios/mine.toml`. Sweep files are named the same way: `gamma_kp` is `./gamma_kp.toml` when
there, else the shipped `sweeps/gamma_kp.toml`.
"""

import fnmatch
import json
import re
from pathlib import Path

from ..locations import SCENARIO_DIR, SWEEP_DIR
from ..text.console_table import table_text
from ..text.suggest import did_you_mean
from .overrides import SET_BY_THE_MASTER, SETTABLE_TRIAL_SETTINGS
from .scenario import parameter_range
from .scenario_source import REFERENCE, read_source, unit_of
from .ssp import ScenarioError, parse_value

SUFFIXES = (".toml", ".ssp")


def shipped_dir():
    return SCENARIO_DIR


def find(argument):
    """The .toml or .ssp file that `argument` names (not checked to exist when given with a suffix)."""
    path = Path(argument)
    if path.suffix in SUFFIXES:
        return path
    if path.suffix or len(path.parts) != 1:
        raise ScenarioError(f"{argument}: not a scenario (a .ssp archive, a .toml source, or the name of one)")
    for candidate in (Path(f"{argument}.toml"), Path(f"{argument}.ssp"), shipped_dir() / f"{argument}.toml"):
        if candidate.is_file():
            return candidate
    names = ", ".join(name for name, _, _ in listing()) or "none"
    raise ScenarioError(f"{argument}: no such scenario here or among the shipped ones ({names})")


def listing(folder=Path(".")):
    """(name, where, one-line description) of the shipped scenarios and those in `folder`."""
    rows = []
    shipped = shipped_dir()
    for path in sorted(shipped.glob("*.toml")):
        rows.append((path.stem, "shipped", _summary_line(path)))
    if Path(folder).resolve() != shipped.resolve():
        seen = set()
        for path in sorted(p for suffix in SUFFIXES for p in Path(folder).glob(f"*{suffix}")):
            line = _summary_line(path) if path.suffix == ".toml" else "(archive)"
            if path.stem not in seen and line is not None:
                seen.add(path.stem)
                rows.append((path.stem, str(path), line))
    return rows


def _summary_line(source):
    """The first sentence of a source's description; None for a .toml that is no scenario source."""
    try:
        description = " ".join(str(read_source(source).get("description", "")).split())
    except ScenarioError:
        return None
    return description.split(". ")[0].rstrip(".")


def format_listing(rows):
    return table_text(("name", "where", "description"), rows)


def parameters_used(unit):
    """Every parameter of `unit` with the value a run uses: the archive's (or --set) value, else the start;
    not those the master sets for each trial."""
    values = {}
    for variable in unit.model_description.modelVariables:
        if variable.causality != "parameter" or variable.name in SET_BY_THE_MASTER:
            continue
        if variable.name in unit.parameters:
            values[variable.name] = unit.parameters[variable.name]
        elif variable.start is not None:
            values[variable.name] = parse_value(variable.type, variable.start, variable.name)
    return values


VECTOR_ELEMENT = re.compile(r"(.+)\[(\d+)\]")


def parameter_rows(scenario):
    """The trial settings and every parameter of both components, a vector's elements as one row: dicts of
    name, value (a list for a vector), unit, min, max, description and whether the scenario sets it."""
    rows = [{"name": f"trials.{name}", "value": value, "unit": "", "min": None, "max": None, "description": "",
             "set": True} for name, value in _trial_settings(scenario.trials).items()]
    for role, unit in scenario.units.items():
        used = parameters_used(unit)
        vectors = {}
        for variable in unit.model_description.modelVariables:
            if variable.name not in used:
                continue
            value, element = used[variable.name], VECTOR_ELEMENT.fullmatch(variable.name)
            row = vectors.get(element.group(1)) if element else None
            if row is not None and len(row["value"]) == int(element.group(2)) - 1:  # the vector's next element
                row["value"].append(value)
                row["set"] = row["set"] or variable.name in unit.parameters
                continue
            low, high = parameter_range(variable) if variable.type in ("Real", "Integer") else (None, None)
            row = {"name": f"{role}.{variable.name}", "value": value, "unit": unit_of(variable) or "",
                   "min": low, "max": high,
                   "description": variable.description or "", "set": variable.name in unit.parameters}
            if element and element.group(2) == "1":  # a vector starts
                vectors[element.group(1)] = row
                row.update(name=f"{role}.{element.group(1)}", value=[value],
                           description=re.sub(r"\b(joint|link) 1\b", r"\1 i", row["description"]))
            rows.append(row)
    return rows


def matching(rows, pattern):
    """The rows whose name matches the glob `pattern`, with or without its `plant.`/`controller.`/`trials.`;
    a pattern that matches none raises ScenarioError naming the closest names."""
    if pattern is None:
        return rows
    chosen = [r for r in rows if fnmatch.fnmatchcase(r["name"], pattern)
              or fnmatch.fnmatchcase(r["name"].partition(".")[2], pattern)]
    if not chosen:
        hint = did_you_mean(pattern, [r["name"] for r in rows])
        raise ScenarioError(f"{pattern}: no setting or parameter matches{hint}")
    return chosen


def start(scenario):
    """Where a trial starts: the reference's first sample (q_d(0), qd_d(0), rad and rad/s) and, for a
    scenario that starts settled, trial 0's q0 (at rest, where the controller holds q_d(0)); else None."""
    from ..task.reference_file import read_reference
    from .initial_state import trial_start

    reference = read_reference(scenario.root / REFERENCE, scenario.arm.n)
    settled = trial_start(scenario, reference, "")
    joints = range(1, reference.q_d.shape[1] + 1)
    return {"q_d": reference.q_d[0].tolist(), "qd_d": reference.qd_d[0].tolist(),
            "settled_q0": None if settled is None else [settled[f"q0[{i}]"] for i in joints]}


def describe(scenario, pattern=None):
    """The trial settings and the parameters of both components (those matching `pattern`, a glob), a vector
    on one line: value, unit, range, description; without a pattern, where a trial starts too."""
    rows = matching(parameter_rows(scenario), pattern)
    lines = [f"scenario {scenario.archive.stem} ({scenario.archive}); system {scenario.name!r}",
             f"  {scenario.system.description}" if scenario.system.description and pattern is None else None,
             f"  communication step {scenario.trials.step_size:g} s, stop time {scenario.system.stop_time:g} s"]
    if pattern is None:
        begin = start(scenario)
        lines.append(f"  reference at t = 0: q_d {_text(begin['q_d'])} rad, qd_d {_text(begin['qd_d'])} rad/s")
        if begin["settled_q0"] is not None:
            lines.append(f"  trial 0 starts settled, at rest on q0 {_text(begin['settled_q0'])} rad")
    for role in ("trials", *scenario.units):
        chosen = [r for r in rows if r["name"].startswith(role + ".")]
        if not chosen:
            continue
        if role == "trials":
            lines.append("trials (set with --set trials.NAME=VALUE):")
            lines.append("  " + "   ".join(f"{r['name']} = {_text(r['value'])}" for r in chosen))
            continue
        table = [(r["name"], ("*" if r["set"] else " ") + _text(r["value"]), r["unit"], _range(r["min"], r["max"]),
                  r["description"]) for r in chosen]
        unit = scenario.units[role]
        lines.append(f"{role} ({unit.fmu.name}, {len(chosen)} {'matching ' if pattern else ''}parameters, a vector "
                     "on one line; * = set by the scenario):")
        lines.append(table_text(None, table, indent=2))
    return "\n".join(line for line in lines if line is not None)


def describe_json(scenario, pattern=None):
    """What `describe` shows, as JSON: {"scenario", "archive", "system", "step_size", "stop_time", "start",
    "parameters": {name: row}}."""
    rows = matching(parameter_rows(scenario), pattern)
    return json.dumps({"scenario": scenario.archive.stem, "archive": str(scenario.archive), "system": scenario.name,
                       "step_size": scenario.trials.step_size, "stop_time": scenario.system.stop_time,
                       "start": start(scenario),
                       "parameters": {r["name"]: {k: v for k, v in r.items() if k != "name"} for r in rows}},
                      indent=1)


def _trial_settings(settings):
    return {name: getattr(settings, name) for name in SETTABLE_TRIAL_SETTINGS}


def _text(value):
    if isinstance(value, list):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return f"{value:.6g}" if isinstance(value, float) else str(value).lower() if isinstance(value, bool) \
        else repr(value) if isinstance(value, str) else str(value)


def _range(low, high):
    low, high = (None if x is None else f"{x:g}" for x in (low, high))
    if low is not None and high is not None:
        return f"[{low}, {high}]"
    return f">= {low}" if low is not None else f"<= {high}" if high is not None else ""


def find_sweep(argument):
    """The sweep file that `argument` names: a path, or the name of ./NAME.toml or of a shipped sweep."""
    path = Path(argument)
    if path.suffix or len(path.parts) != 1:
        return path
    for candidate in (Path(f"{argument}.toml"), SWEEP_DIR / f"{argument}.toml"):
        if candidate.is_file():
            return candidate
    names = ", ".join(name for name, _ in sweep_listing()) or "none"
    raise ScenarioError(f"{argument}: no such sweep here or among the shipped ones ({names})")


def sweep_listing():
    """(name, the question it asks: its opening comment, up to the first indented comment line) of each
    shipped sweep."""
    rows = []
    for path in sorted(SWEEP_DIR.glob("*.toml")):
        question = []
        for line in path.read_text(encoding="utf-8").splitlines():
            if not line.startswith("# ") or line.startswith("#  "):
                break
            question.append(line[2:].strip())
        rows.append((path.stem, " ".join(question)))
    return rows
