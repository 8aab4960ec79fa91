"""`ilc-fmi regress`: FMU outputs compared with committed references, case by case.

    regression/cases/<name>.toml        what runs and how closely it must agree (see cases.py)
    regression/references/<name>.csv    the compared signals, decimated, written by `update_case`
"""

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..files.regular import write_atomically
from ..locations import REGRESSION_DIR
from . import report
from .cases import Case, CaseError, Tolerance, load_case
from .compare import Comparison, Finding, ReferenceFileError, compare, parse_csv, read_reference, to_csv
from .run import Artifacts, RunFailed, run_case

__all__ = ["Artifacts", "CaseError", "Outcome", "check_case", "find_cases", "load_case", "update_case"]

CASES_DIR = REGRESSION_DIR / "cases"


def find_cases(names=(), cases_dir=CASES_DIR):
    """Case files by name (`plant_cs`, looked up in cases_dir) or path; all of cases_dir when none given."""
    if not names:
        found = sorted(Path(cases_dir).glob("*.toml"))
        if not found:
            raise CaseError(f"{cases_dir}: no case files (*.toml)")
        return found
    paths = []
    for name in names:
        path = Path(name) if name.endswith(".toml") or "/" in name else Path(cases_dir) / f"{name}.toml"
        if not path.is_file():
            raise CaseError(f"{name}: no such case file ({path})")
        paths.append(path)
    return paths


@dataclass
class Outcome:
    case: Case
    comparison: Comparison
    compared: int = 0  # signals
    plot: Path | None = None

    @property
    def passed(self):
        return self.comparison.passed

    @property
    def findings(self):
        return self.comparison.findings

    def report(self):
        return report.text(self)


def _selected(case, run):
    """The case's signals, by name, decimated: (time, name -> array)."""
    names = []
    for entry in case.signals:
        matches = [entry] if entry in run.signals else [n for n in run.signals if n.split("[")[0] == entry]
        if not matches:
            stems = sorted({n.split("[")[0] for n in run.signals})
            raise CaseError(f"{case.path}: signals: {entry!r} is not an output (outputs: {', '.join(stems)})")
        names += [n for n in matches if n not in names]
    for key in case.tolerance_overrides:
        if not any(key in (n, n.split("[")[0]) for n in names):
            raise CaseError(f"{case.path}: [tolerance.{key}] matches none of the compared signals")
    d = case.decimate
    return run.time[::d], {n: np.asarray(run.signals[n])[::d] for n in names}


def _run(case, artifacts):
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-regress-") as work:
        return _selected(case, run_case(case, artifacts, work))


def _as_case(case):
    return case if isinstance(case, Case) else load_case(case)


def check_case(case, artifacts=None, report_dir=None):
    """Run a case (a Case or the path of its file) and compare it with its reference.

    Raises CaseError for bad input; a run that stops, a missing or unreadable reference and any signal
    outside its tube are failures of the returned Outcome. With `report_dir`, a failure writes
    `<report_dir>/<case>.png`.
    """
    case = _as_case(case)
    artifacts = artifacts or Artifacts()
    try:
        time, result = _run(case, artifacts)
    except RunFailed as err:
        return Outcome(case, Comparison([Finding(f"the run stopped: {err}")]))
    try:
        ref_time, reference = read_reference(case.reference_path)
    except ReferenceFileError as err:
        hint = " (`ilc-fmi regress --update` writes it)" if not case.reference_path.exists() else ""
        return Outcome(case, Comparison([Finding(f"{err}{hint}")]))
    outcome = Outcome(case, compare(time, result, ref_time, reference, case.tolerance_for), compared=len(result))
    if not outcome.passed and report_dir is not None:
        with report.ReportFolder(report_dir, keep_previous=True) as folder:
            folder.plot(outcome)
    return outcome


def update_case(case, artifacts=None):
    """Run a case and (re)write its reference; return a line that says what changed."""
    case = _as_case(case)
    try:
        time, result = _run(case, artifacts or Artifacts())
    except RunFailed as err:
        raise CaseError(f"{case.path}: cannot make the reference, the run stopped: {err}") from None
    bad = [name for name, values in result.items() if not np.all(np.isfinite(values))]
    if bad:
        raise CaseError(f"{case.path}: cannot make the reference, {bad[0]} is not finite")
    path = case.reference_path
    text = to_csv(time, result)
    old = path.read_text() if path.is_file() else None
    if old == text:
        return f"{case.name}: unchanged ({path})"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, lambda f: f.write(text.encode()))  # never through a link
    size = f"{len(time)} samples, {len(result)} signals, {len(text) // 1024} KiB"
    if old is None:
        return f"{case.name}: new reference ({size}) {path}"
    return f"{case.name}: updated ({size}) {path}: {_changes(old, text, path)}"


def _changes(old, new, path):
    """What differs between two reference texts, in one line."""
    try:
        old_time, old_signals = parse_csv(old, path)
    except ReferenceFileError:
        return "the old file was not a reference"
    new_time, new_signals = parse_csv(new, path)
    comparison = compare(new_time, new_signals, old_time, old_signals, lambda _name: Tolerance())  # any difference
    changed = [f for f in comparison.findings if f.deviation is not None]
    parts = [f.message.split(" (run")[0] for f in comparison.findings if f.deviation is None]
    if changed:
        top = max(changed, key=lambda f: abs(f.deviation))
        parts.append(f"{len(changed)} of {len(new_signals)} signals changed, the most {top.signal} by "
                     f"{top.deviation:+.3e} at t = {top.time:.6g} s")
    return "; ".join(parts) or "formatting only"
