"""`ilc-fmi simulate`: the trials of a scenario archive, their results folder, tables and plots."""

import functools
import hashlib
import json
import os
import re
import sys
import tempfile
import time as clock
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..arm.kinematics import kinematics_functions
from ..fmu.controller import resample
from ..fmu.controller.memory import parse_memory
from ..scenario.catalog import parameters_used
from ..scenario.initial_state import at_rest, joint_vector, parameter_value, trial_start
from ..scenario.law_settings import check_law_settings
from ..scenario.law_trust import check_scenario_law
from ..scenario.overrides import apply_overrides
from ..scenario.scenario import load_scenario
from ..scenario.scenario_source import REFERENCE
from ..scenario.ssp import IDENTIFIER, ScenarioError
from ..scenario.state_schema import summary_problem
from ..task.reference_file import Reference, read_reference
from . import criteria, report, results
from .master import Master, TrialFailed
from .progress import Progress

DIVERGENCE_BOUND_DEG = 45.0  # far beyond any tracking error: the arm is running away
# A rise that the draw of the non-repetitive effects cannot explain: over 100 trials of `ellipse` the RMS
# reaches at most 1.36 times its lowest (1.26 with no model error and no learning).
DIVERGENCE_RISE = 1.5

STEP_TOLERANCE = 1e-5  # relative: a step this close to the reference's period is that period (the controller's)


def _check_time_grid(scenario, reference, where):
    """The reference on the scenario's communication grid."""
    settings = scenario.trials
    if abs(reference.time[-1] - scenario.system.stop_time) > 1e-9 * max(1.0, scenario.system.stop_time):
        raise ScenarioError(f"{where}: the reference ends at {reference.time[-1]!r} s but the scenario's "
                            f"DefaultExperiment stopTime is {scenario.system.stop_time!r} s")
    if settings.step_size and abs(settings.step_size - reference.dt) > STEP_TOLERANCE * reference.dt:
        # Another communication step: the controller resamples the reference onto its grid, and so do the results.
        time = resample.grid(float(reference.time[-1]), settings.step_size)
        return Reference(time, *resample.hermite5(reference.dt, reference.q_d, reference.qd_d, reference.qdd_d, time))
    return reference


def tool_path(arm, q):
    """The tool point's path (N, 3) over the joint positions q (N, n)."""
    return np.array(_tool_pose_map(arm, len(q))(q.T)[0]).T


@functools.cache
def _tool_pose_map(arm, n):
    """The tool pose over n samples in one call: made once per length (making the map costs as much as a call)."""
    pose, _ = kinematics_functions(arm)
    return pose.map(n)


def default_results_folder(archive, applied=None):
    """results/<archive's file name without .ssp>: a scenario is its file, not the name inside it. With values
    set over the archive's, results/<name>-<values set>, so that a variant never replaces the baseline."""
    stem = Path(archive).stem
    if not IDENTIFIER.fullmatch(stem):
        raise results.ResultsError(f"{archive}: cannot name a results folder after {stem!r}; give one with --out")
    return Path("results") / (f"{stem}-{variant_name(applied)}" if applied else stem)


VARIANT_NAME_MAX = 40


def variant_name(applied):
    """A folder name for the values set ({name: typed value}): readable (`gamma=0.8`, `Kp2=500`, joined by
    `-` in name order), bounded (past VARIANT_NAME_MAX characters, cut and ended by a digest of all values
    set) and deterministic (the same values give the same name, whatever their order on the command line)."""
    keys = {name: name.partition(".")[2] for name in applied}
    parts = []
    for name in sorted(applied):
        key = keys[name] if list(keys.values()).count(keys[name]) == 1 else name
        value = applied[name]
        text = str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, float) else \
            str(value)
        parts.append(re.sub(r"[^A-Za-z0-9._=+-]", "", f"{key}={text}"))  # Kp[2] -> Kp2
    name = "-".join(parts)
    if len(name) <= VARIANT_NAME_MAX:
        return name
    digest = hashlib.sha256(json.dumps(applied, sort_keys=True).encode()).hexdigest()[:8]
    head = name[:VARIANT_NAME_MAX - 9]
    return f"{head.rsplit('-', 1)[0] if '-' in head else head}-{digest}"


def _differences(summary, scenario, parameters):
    """What differs between the run recorded in `summary` and this one: parameters, trial settings, members."""
    differences = []
    recorded = summary.get("parameters", {})
    for role, now in parameters.items():
        before = recorded.get(role, {})
        for name in sorted(set(before) | set(now)):
            if before.get(name) != now.get(name):
                differences.append(f"{role}.{name} {before.get(name, 'unset')} -> {now.get(name, 'unset')}")
    settings = asdict(scenario.trials)
    for name, value in settings.items():
        if summary.get("settings", {}).get(name) != value:
            differences.append(f"trials.{name} {summary.get('settings', {}).get(name, 'unset')} -> {value}")
    if not differences:
        members = summary.get("archive_members", {})
        differences = [f"{name} changed" for name in sorted(set(members) | set(scenario.members))
                       if members.get(name) != scenario.members.get(name)]
    return differences


def _run_digest(scenario, overrides):
    """The identity of a run's inputs: the archive's content and the values set over it."""
    return hashlib.sha256(f"{scenario.digest}\0{json.dumps(overrides, sort_keys=True)}".encode()).hexdigest()


def _check_resume(summary, scenario, parameters, digest, out):
    if summary.get("digest") != digest:
        differences = _differences(summary, scenario, parameters) or ["the archive's content"]
        shown = ", ".join(differences[:4]) + (f" and {len(differences) - 4} more" if len(differences) > 4 else "")
        raise results.ResultsError(f"{out}: holds a run of another scenario ({shown}); run without --resume "
                                   "to start over, or choose another --out")


def divergence(trials, bound_deg=None):
    """Why the run looks divergent, or None: the worst joint's max |e| passed `bound_deg` (default
    DIVERGENCE_BOUND_DEG), or the RMS error over all joints rose in the last 2 trials and now stands at
    DIVERGENCE_RISE times its lowest so far or more."""
    bound_deg = DIVERGENCE_BOUND_DEG if bound_deg is None else bound_deg
    worst = [max(t["max_abs_error_deg"]) for t in trials]
    if worst and worst[-1] > bound_deg:
        return f"trial {trials[-1]['trial']}: max |e| {worst[-1]:.3g} deg is above {bound_deg:g} deg"
    rms = [t["rms_all_deg"] for t in trials]
    lowest = int(np.argmin(rms)) if rms else 0
    if len(rms) >= 3 and rms[-3] < rms[-2] < rms[-1] and rms[-1] >= DIVERGENCE_RISE * rms[lowest]:
        return (f"RMS error rose in 2 trials running, to {rms[-1] / rms[lowest]:.3g} times its lowest "
                f"({rms[lowest]:.3g} deg in trial {trials[lowest]['trial']}): {rms[-3]:.3g} -> {rms[-2]:.3g} -> "
                f"{rms[-1]:.3g} deg (trials {trials[-3]['trial']} to {trials[-1]['trial']}); lower gamma or add "
                "a Q-filter")
    return None


@dataclass
class _Options:
    count: int  # trials to have in the end
    resume: bool
    chosen: bool  # the user named the results folder
    compact: bool  # trial signals as compressed .npz, else CSV
    signals: bool  # write each trial's signals at all (without: the summary and the memories only)
    plots: bool  # draw the run's figures at the end
    echo: object
    progress: Progress
    warn: object


class Fresh:
    """What a run loads for itself alone: the archive unpacked into the run's own folder, the reference and
    its tool path, the FMUs instantiated (and freed at the end). A sweep's worker keeps them from point to
    point instead (`sweep.worker`), with the same four calls."""

    def scenario(self, archive, work):
        return load_scenario(archive, work)

    def reference(self, path, n_joints):
        return read_reference(path, n_joints)

    def reference_tool_path(self, arm, q_d):
        return tool_path(arm, q_d)

    def master(self, scenario, time):
        """A context manager giving the Master of `scenario`'s trials on `time`."""
        return Master(scenario, time)


def simulate(archive, out=None, trials=None, resume=False, echo=print, progress=None, overrides=None, warn=None,
             compact=True, plots=True, signals=True, loads=None, trusted_laws=()):
    """Run a scenario's trials; return the summary. Results go to `out` (default results/<archive name>).

    `overrides` ({name: text}, as `--set` takes them) are set over the archive's values; `warn`
    (default: standard error) hears that the run looks divergent; `compact` writes each trial's
    signals as one compressed .npz (lossless, numpy.load reads it; the reference once, in reference.npz),
    without it as CSV; without `plots`
    the figures are left out (a sweep's points: they cost more than a short run's trials); without
    `signals` neither the trials' and the floor's signals nor the figures drawn from them are written,
    only the summary and the learning memories. `loads` (default `Fresh()`) gives the loaded scenario, with
    nothing set over its archive's values, its reference and its Master. A law that is not shipped runs only
    when its module is in `trusted_laws` or ILC_FMI_TRUSTED_LAWS (`law_trust`).
    """
    archive = Path(archive)
    loads = loads or Fresh()
    warn = warn or (lambda line: print(f"ilc-fmi: warning: {line}", file=sys.stderr))
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-") as work:
        scenario = loads.scenario(archive, work)
        applied = apply_overrides(scenario, overrides or {})
        check_scenario_law(scenario, trusted_laws)
        reference_path = scenario.root / REFERENCE
        if not reference_path.is_file():
            raise ScenarioError(f"{archive}: no {REFERENCE} in the archive")
        reference = loads.reference(reference_path, scenario.arm.n)
        reference = _check_time_grid(scenario, reference, archive)
        check_law_settings(scenario, reference, archive)
        options = _Options(count=trials if trials is not None else scenario.trials.count, resume=resume,
                           chosen=out is not None, compact=compact, plots=plots and signals, signals=signals,
                           echo=echo,
                           progress=progress or Progress(), warn=warn)
        if out is None:
            out = default_results_folder(archive, applied)
            if applied:
                echo(f"results go to {out} (named for the values set; --out chooses another folder)")
        out = Path(out)
        with results.RunFolder(out) as folder:
            return _run(scenario, applied, reference, reference_path, folder, _Memories(folder, work), options,
                        loads)


class _Memories:
    """The learning memories of a run: the controller reads and writes them in a private folder, and each
    one it writes is copied into the results folder through the folder's own rule."""

    def __init__(self, folder, work):
        self.folder, self.staged = folder, Path(work) / "memories"
        self.staged.mkdir()

    def path(self, trial):
        return str(self.staged / results.memory_name(trial))

    def take_in(self, trial, n_samples, n_joints):
        """The results folder's memory for `trial`, checked, where the controller reads it."""
        name, read = results.memory_name(trial), []
        parse_memory(lambda limit: read.append(self.folder.read(name, limit)) or read[0], n_samples,
                     self.folder.out / name, n_joints)
        Path(self.path(trial)).write_bytes(read[0])

    def public(self, err):
        """The TrialFailed `err` with the memories' private folder, which the controller names, replaced by the
        results folder they are kept in."""
        return err.naming(self.staged, f"{self.folder.out}{os.sep}")

    def keep(self, trial):
        """The memory the controller wrote for `trial` into the results folder; the one before it is let go."""
        staged = Path(self.path(trial))
        if staged.is_file():
            data = staged.read_bytes()
            self.folder.write(results.memory_name(trial), lambda f: f.write(data))
        Path(self.path(trial - 1)).unlink(missing_ok=True)


def _run(scenario, applied, reference, reference_path, folder, memories, options, loads):
    out, archive, echo, progress = folder.out, scenario.archive, options.echo, options.progress
    previous = folder.previous
    parameters = {role: parameters_used(unit) for role, unit in scenario.units.items()}
    digest = _run_digest(scenario, applied)
    summary = results.read_summary(folder) if options.resume and previous else None
    if summary is not None:
        wrong = summary_problem(summary)
        if wrong:
            raise results.ResultsError(f"{out / 'summary.json'}: not a summary this run can resume ({wrong}); run "
                                       "without --resume to start over, or choose another --out")
        _check_resume(summary, scenario, parameters, digest, out)
        if summary.get("compact", False) != options.compact:
            raise results.ResultsError(f"{out}: the run being resumed writes its trials as "
                                       f"{'.npz' if summary.get('compact') else 'CSV'}; resume it "
                                       f"{'without' if summary.get('compact') else 'with'} --csv")
        if summary.get("signals", True) != options.signals:
            kept = summary.get("signals", True)
            raise results.ResultsError(f"{out}: the run being resumed {'writes' if kept else 'does not write'} "
                                       f"its trials' signals; resume it {'without' if kept else 'with'} "
                                       "--summary-only")
    elif not options.chosen:
        folder.refuse_other_archive(archive)
    folder.start(archive, digest, keep_previous=summary is not None)
    done = results.completed_trials(folder, summary)
    if done:
        memories.take_in(len(done), len(reference), reference.n_joints)
        echo(f"resuming {scenario.name} after trial {done[-1]['trial']} ({out})")
    summary = {
        "scenario": archive.stem,
        "system": scenario.name,
        "archive": archive.name,
        "digest": digest,
        "archive_digest": scenario.digest,
        "overrides": applied,
        "settings": asdict(scenario.trials),
        "parameters": parameters,
        "archive_members": scenario.members,
        "samples": len(reference),
        "step_size_s": reference.dt,
        "range_deg": np.degrees(np.ptp(reference.q_d, axis=0)).tolist(),
        "compact": options.compact,
        "signals": options.signals,
        "trials": done,
    }
    folder.record("summary.json")
    if options.signals and options.compact:
        folder.write(results.REFERENCE_SIGNALS, results.reference_writer(reference.time, reference.q_d))
    reference_parameter = {"reference": str(reference_path)}
    tool_d = loads.reference_tool_path(scenario.arm, reference.q_d)
    with loads.master(scenario, reference.time) as master:
        for k in range(len(done), options.count):
            started = clock.perf_counter()
            folder.record(results.memory_name(k + 1))
            memory = {"memory_in": memories.path(k) if k > 0 else "", "memory_out": memories.path(k + 1)}
            try:
                record = master.run_trial(k, dict(reference_parameter, **memory),
                                          progress.trial(f"trial {k} ({k + 1} of {options.count})",
                                                         left=options.count - k - 1 + scenario.trials.floor),
                                          trial_start(scenario, reference, memory["memory_in"]))
            except TrialFailed as err:
                failed = memories.public(err)
                summary["stopped"] = str(failed)
                results.write_summary(folder, summary)
                raise failed from None
            memories.keep(k + 1)
            signals = results.signals_of(record, reference)
            if options.signals:
                name = results.trial_name(k, options.compact)
                folder.write(name, results.signals_writer(name, reference.time, signals))
            stats = dict(results.error_statistics(signals["e"]), **results.effort_statistics(signals),
                         **results.tool_error_statistics(tool_d, tool_path(scenario.arm, signals["q"])))
            summary["trials"].append({"trial": k, **stats})
            results.write_summary(folder, summary)
            worst = int(np.argmax(stats["max_abs_error_deg"]))
            echo(f"trial {k}: max |e| {report.number(stats['max_abs_error_deg'][worst])} deg (joint {worst + 1}), "
                 f"RMS {report.number(stats['rms_all_deg'])} deg [{clock.perf_counter() - started:.1f} s]")
            why = divergence(summary["trials"])
            if why and why != summary.get("diverging"):
                summary["diverging"] = why
                results.write_summary(folder, summary)
                options.warn(why)
            criterion = scenario.trials.stop_max_error_deg
            if criterion and max(stats["max_abs_error_deg"]) < criterion:
                echo(f"stop: every joint's max |e| is below {criterion} deg")
                break
        if scenario.trials.floor:
            echo("floor: trial 0 with the plant's own inverse dynamics as feedforward ...")
            floor_signals = _run_floor(master, scenario, reference, reference_parameter, progress)
            if options.signals:
                name = results.floor_name(options.compact)
                folder.write(name, results.signals_writer(name, reference.time, floor_signals))
            summary["floor"] = results.error_statistics(floor_signals["e"])
            results.write_summary(folder, summary)

    summary["convergence"] = criteria.summarise(summary["trials"], summary.get("floor"),
                                                joint_vector(scenario.units["controller"], "tau_max"),
                                                criteria.repeats_exactly(scenario.units["plant"]))
    results.write_summary(folder, summary)
    if options.plots:
        _plot(folder, summary, reference, tool_d, options, scenario.arm)
    echo(report.convergence_table(summary))
    for line in criteria.describe(summary["convergence"], len(summary["trials"])):
        echo(line)
    if scenario.trials.paper_table_iii:
        echo(report.table_iii(summary))
    echo(f"results: {out}")
    return summary


def _plot(folder, summary, reference, tool_d, options, arm):
    for name in report.PLOTS:
        folder.record(name)
    options.echo(f"plots: {', '.join(report.PLOTS)} ...")
    first = _load_signals(folder, summary["trials"][0]["trial"], options.compact, reference.q_d)
    last = _load_signals(folder, summary["trials"][-1]["trial"], options.compact, reference.q_d)

    def learned_by(trial):
        name = results.memory_name(trial)
        return parse_memory(lambda limit: folder.read(name, limit), len(reference), folder.out / name,
                            reference.n_joints)

    learned = {e["trial"]: learned_by(e["trial"]) for e in summary["trials"] if e["trial"] > 0}
    curves = report.RunCurves(time=reference.time, q_d=reference.q_d, first=first, last=last, tau_ilc=learned,
                              tool_d=tool_d, tool={s["trial"]: tool_path(arm, s["q"]) for s in (first, last)})
    report.plot_run(folder, summary, curves)


def plant_model_as_nominal(scenario):
    """The controller's nominal-model parameters set to the plant's own values: {"nominal.<name>": value}."""
    plant = scenario.units["plant"]
    controller = scenario.units["controller"]
    nominal = {}
    for variable in plant.model_description.modelVariables:
        name = f"nominal.{variable.name}"
        if name in controller.variables:
            nominal[name] = float(parameter_value(plant, variable.name))
    return nominal


def disturbance_alone(scenario):
    """`--set` overrides ({name: text}) that run a loaded scenario's trials with no model error and no learning:
    the plant's own model as the controller's, gamma 0. What the trials' errors are then is what the
    non-repetitive effects leave by themselves, trial by trial (the floor of every trial, not only of trial 0)."""
    overrides = {f"controller.{name}": repr(value) for name, value in plant_model_as_nominal(scenario).items()}
    overrides["controller.gamma"] = "0"
    return overrides


def _run_floor(master, scenario, reference, reference_parameter, progress):
    """Trial 0 again with the plant's own inverse dynamics as the controller's feedforward."""
    parameters = dict(reference_parameter, memory_in="", memory_out="", **plant_model_as_nominal(scenario))
    start = None
    if scenario.trials.start == "settled":  # held by the plant's own inverse dynamics: at rest on q_d(0)
        start = at_rest(reference.q_d[0])
    record = master.run_trial(0, parameters, progress.trial("floor"), start)
    return results.signals_of(record, reference)


def _load_signals(folder, trial, compact, q_d):
    name = results.trial_name(trial, compact)
    _, signals = results.parse_signals(folder.read(name, results.MAX_TRIAL_BYTES), name, q_d)
    return dict(signals, trial=trial)
