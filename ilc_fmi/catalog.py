"""What scenarios there are, and what is in one: `ilc-fmi scenarios` and `ilc-fmi show`.

A scenario is named on the command line by a path (`scenarios/ellipse.ssp`, `mine.toml`) or by
a name: `mine` is `./mine.toml` or `./mine.ssp` when one is there, else the shipped
`scenarios/mine.toml`. Sweep files are named the same way: `gamma_kp` is `./gamma_kp.toml` when
there, else the shipped `sweeps/gamma_kp.toml`.
"""

from pathlib import Path

from .locations import SCENARIO_DIR, SWEEP_DIR
from .overrides import SET_BY_THE_MASTER
from .scenario_source import read_source, unit_of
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
    first = description.split(". ")[0].rstrip(".")
    return first if len(first) <= 100 else first[:97] + "..."


def format_listing(rows):
    width = max((len(name) for name, _, _ in rows), default=4)
    lines = [f"{'name':<{width}}  {'where':<8}  description"]
    lines += [f"{name:<{width}}  {where:<8}  {text}" for name, where, text in rows]
    return "\n".join(lines)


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


def describe(scenario):
    """The trial settings and every parameter of both components: value, unit, range, description."""
    settings = scenario.trials
    lines = [f"scenario {scenario.archive.stem} ({scenario.archive}); system {scenario.name!r}",
             f"  {scenario.system.description}" if scenario.system.description else None,
             "trials (set with --set trials.NAME=VALUE):",
             f"  trials.count = {settings.count}   trials.seed = {settings.seed}   trials.floor = "
             f"{str(settings.floor).lower()}   trials.stop_max_error_deg = {settings.stop_max_error_deg:g}   "
             f"trials.paper_table_iii = {str(settings.paper_table_iii).lower()}",
             f"  communication step {settings.step_size:g} s, stop time {scenario.system.stop_time:g} s"]
    for role, unit in scenario.units.items():
        used = parameters_used(unit)
        rows = []
        for variable in unit.model_description.modelVariables:
            if variable.name not in used:
                continue
            unit_name = unit_of(variable) or ""
            span = _range(variable.min, variable.max)
            value = used[variable.name]
            text = f"{value:.6g}" if isinstance(value, float) else str(value).lower() if isinstance(value, bool) \
                else repr(value) if isinstance(value, str) else str(value)
            mark = "*" if variable.name in unit.parameters else " "
            rows.append((f"{role}.{variable.name}", mark + text, unit_name, span, variable.description or ""))
        widths = [max(len(r[i]) for r in rows) for i in range(4)]
        lines.append(f"{role} ({unit.fmu.name}, {len(rows)} parameters; * = set by the scenario):")
        lines += [f"  {n:<{widths[0]}}  {v:>{widths[1]}}  {u:<{widths[2]}}  {s:<{widths[3]}}  {d}"
                  for n, v, u, s, d in rows]
    return "\n".join(line for line in lines if line is not None)


def _range(low, high):
    low, high = (None if x is None else f"{float(x):g}" for x in (low, high))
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
