"""The `ilc-fmi` command: a thin layer over build and simulate."""

import argparse
import contextlib
import logging
import os
import sys
from pathlib import Path

from .text.printed import EscapingStream, escaped, names, one_line

DESCRIPTION = """\
Iterative learning control of a serial robot arm (the paper's: a KUKA LBR iiwa 14) as an FMI co-simulation.

  ilc-fmi build                            make the reference, both FMUs and the scenario archives
  ilc-fmi arms                             list the shipped arms and the arm files in ./arms/
  ilc-fmi arm show iiwa14                  an arm's joint table, limits and inertial sets
  ilc-fmi arm fmu my_arm.toml --out my_arm.fmu   the plant FMU of any arm file
  ilc-fmi arm import robot.urdf --name my_arm   an arm file (my_arm.toml) from a URDF's serial chain
  ilc-fmi scenarios                        list the shipped scenarios and those in this folder
  ilc-fmi scenario new --arm iiwa14 --out mine.toml   the ellipse task for an arm, as a scenario source
  ilc-fmi show ellipse                     every parameter and trial setting of a scenario
  ilc-fmi show ellipse 'gamma*'            only the names that match
  ilc-fmi simulate scenarios/ellipse.ssp   run the trials, print Table III beside the paper's
  ilc-fmi simulate ellipse --set controller.gamma=0.5   the same with a value changed, in results/ellipse-gamma=0.5
  ilc-fmi analyze ellipse                  does learning converge, and how fast: by the model and the FMUs
  ilc-fmi sweep gamma_kp                   run a shipped parameter study on every core (or a Dask cluster)
  ilc-fmi sweeps                           list the shipped sweeps
  ilc-fmi regress                          compare FMU outputs with the committed references

Every command has --help.
"""
DIVERGED = 3  # exit status of `simulate` and `sweep --fail-on-divergence` when a run diverged


LOG = logging.getLogger("ilc_fmi")  # what the commands tell on standard error; their results go to standard output


class UserError(Exception):
    """An error a user can fix; printed as one line, without traceback."""


def _error_line(err):
    """An error's message as the one line the command prints (libxml's and others' may span lines), bounded and
    with its control characters escaped."""
    return "ilc-fmi: error: " + one_line(err)


def _build(args):
    from .build import build_all, format_table_ii

    sources = [Path(s) for s in args.scenarios] or None
    for source in sources or []:
        if source.suffix != ".toml" or not source.is_file():
            raise UserError(f"{source}: no such scenario source (expected scenarios/<name>.toml)")
    failed = []
    built = build_all(Path(args.build_dir), sources, failed=failed)
    print(format_table_ii(built["reference"]))
    for err in failed:
        print(_error_line(err), file=sys.stderr)
    return 1 if failed else 0


def _trusted_laws(args):
    """The modules of user's laws this command may run: --allow-law's and ILC_FMI_TRUSTED_LAWS's, checked."""
    from .scenario.law_trust import trusted_modules

    return trusted_modules(args.allow_law)


def _archive(argument, build_dir, echo):
    """The .ssp archive that the command line's SCENARIO names, packed from its .toml source when there
    is one (cached: only when the source or the FMUs changed)."""
    from . import locations
    from .build import build_all
    from .scenario import catalog

    path = catalog.find(argument)
    source = path.with_suffix(".toml")
    archive = locations.archive_path(source, build_dir) if source.is_file() else path.with_suffix(".ssp")
    LOG.debug(f"{argument}: {path}, build folder {build_dir}")
    if source.is_file():
        echo(f"scenario {source}: checking the build (reference, FMUs, archive) ...")
        build_all(Path(build_dir), [source], echo=echo)
    elif not archive.is_file():
        raise UserError(f"{path}: no such scenario (no {archive.name}, and no {source.name} to pack it from)")
    return archive


def _scenarios(args):
    from .scenario import catalog

    print(catalog.format_listing(catalog.listing()))
    return 0


def _arms(args):
    from .arm.listing import arms_text

    print(arms_text())
    return 0


def _arm_show(args):
    from .arm import load_arm
    from .arm.listing import arm_text

    print(arm_text(load_arm(args.arm)))
    return 0


def _refuse_to_replace(out, force):
    """A file the user names is replaced only with --force, and then only when it is a regular file
    (files.write_atomically: a temporary file beside it renamed over it, never through a link)."""
    if os.path.lexists(out) and not force:
        raise UserError(f"{out}: exists; --force replaces it")


def _arm_fmu(args):
    import shutil

    from .arm import load_arm
    from .build import arm_build_dir
    from .files.regular import write_atomically
    from .fmu.plant import build_plant_fmu

    arm = load_arm(args.arm)
    out = Path(args.out)
    if out.suffix != ".fmu":
        raise UserError(f"{out}: the FMU's file name must end in .fmu")
    _refuse_to_replace(out, args.force)
    # beside the arm's build, not in it: the build's plant starts on its reference, this one at the arm's home
    fmu = build_plant_fmu(arm_build_dir(args.build_dir, arm) / "alone",
                          fmi_version="3.0" if args.fmi == "3" else "2.0",
                          progress=lambda message: LOG.info(f"plant: {message}"), arm=arm)
    if out.resolve() != fmu.resolve():
        with open(fmu, "rb") as built:
            write_atomically(out, lambda f: shutil.copyfileobj(built, f))
    print(out)
    return 0


def _show(args):
    import tempfile

    from .scenario import catalog
    from .scenario.overrides import apply_overrides, parse_overrides
    from .scenario.scenario import load_scenario

    archive = _archive(args.scenario, args.build_dir, echo=LOG.info)
    with tempfile.TemporaryDirectory(prefix="ilc-fmi-show-") as work:
        scenario = load_scenario(archive, work)
        apply_overrides(scenario, parse_overrides(args.set))
        print((catalog.describe_json if args.json else catalog.describe)(scenario, args.pattern))
    return 0


def _simulate(args):
    from .run.simulate import Progress, simulate
    from .scenario.overrides import parse_overrides

    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials {args.trials}: needs at least 1 trial")
    overrides = parse_overrides(args.set)
    echo = (lambda line: None) if args.quiet else print
    trusted_laws = _trusted_laws(args)
    archive = _archive(args.scenario, args.build_dir, echo=LOG.info)
    summary = simulate(archive, out=args.out, trials=args.trials, resume=args.resume, echo=echo, warn=LOG.warning,
                       progress=Progress(quiet=args.quiet), overrides=overrides, compact=not args.csv,
                       signals=not args.summary_only, trusted_laws=trusted_laws)
    return DIVERGED if args.fail_on_divergence and summary.get("diverging") else 0


def _sweep(args):
    from .sweep import engine_for, load_sweep, plan, run_sweep

    if args.workers is not None and args.workers < 0:
        raise UserError(f"--workers {args.workers}: needs 0 (in this process) or more")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers and --scheduler: choose one (a scheduler's cluster has its own workers)")
    dask_config = None
    if args.dask_config:
        from .sweep.dask_config import read_settings

        dask_config = read_settings(args.dask_config)
    from .scenario.catalog import find_sweep

    trusted_laws = _trusted_laws(args)
    sweep = load_sweep(find_sweep(args.sweep))
    # the cluster starts in the background while the build is checked and the points are planned
    with engine_for(args.workers, args.scheduler, dask_config) as engine:
        archive = _archive(sweep.scenario_argument(), args.build_dir, echo=LOG.info)
        points = plan(sweep, archive, trusted_laws)
        records = run_sweep(sweep, points, archive, out=args.out, resume=args.resume, keep_signals=args.keep_signals,
                            engine=engine, trusted_laws=trusted_laws)
    if any(r["status"] == "failed" for r in records):
        return 1
    return DIVERGED if args.fail_on_divergence and any(r["status"] == "diverged" for r in records) else 0


def _sweeps(args):
    from .scenario import catalog
    from .text.console_table import table_text

    print(table_text(("name", "question"), catalog.sweep_listing()))
    return 0


def _analyze(args):
    import json

    from .analysis.analyze import analyze, as_json, plot, table
    from .scenario.overrides import parse_overrides

    echo = (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr))
    if args.robust:
        return _analyze_robust(args, echo)
    trusted_laws = _trusted_laws(args)
    archive = _archive(args.scenario, args.build_dir, echo=echo)
    route = args.route or "both"
    routes = ("model", "measured") if route == "both" else (route,)
    with _analysis_folder(args, archive) as folder:
        analysis = analyze(archive, parse_overrides(args.set), model=args.model, routes=routes, echo=echo,
                           trusted_laws=trusted_laws)
        path = plot(analysis, folder, archive)
    print(json.dumps(as_json(analysis), indent=1) if args.json else f"{table(analysis)}\nplot: {path}")
    return 0


@contextlib.contextmanager
def _analysis_folder(args, archive):
    """The results folder that convergence_map.png goes into, taken as a run takes it (locked while the analysis
    runs, checked, with its manifest); without --out the archive's own, as `simulate` would choose it."""
    from .run.results import RunFolder
    from .run.simulate import default_results_folder

    with RunFolder(args.out or default_results_folder(archive)) as folder:
        if args.out is None:
            folder.refuse_other_archive(archive)
        yield folder


def _analyze_robust(args, echo):
    import json

    from .analysis import robust
    from .analysis.analyze import plot
    from .scenario.overrides import parse_overrides

    if args.model != "plant":
        raise UserError("--robust varies the plant: it runs the plant's model (--model plant)")
    if args.route == "measured":
        raise UserError("--robust runs the model route over the set; --route both adds the FMUs' for the worst plant")
    archive = _archive(args.scenario, args.build_dir, echo=echo)
    with _analysis_folder(args, archive) as folder:
        found = robust.robust(archive, parse_overrides(args.set), measured_worst=args.route == "both", echo=echo)
        path = plot(found["worst_analysis"], folder, archive)
    print(json.dumps(robust.as_json(found), indent=1) if args.json else f"{robust.table(found)}\nplot: {path}")
    return 0


def _scenario_new(args):
    from .new_scenario import scenario_text
    from .scenario.ssp import IDENTIFIER
    from .task.arm_view import UnknownArm, arm_view
    from .task.ellipse_task import PlacementError

    out = Path(args.out)
    if out.suffix != ".toml" or not IDENTIFIER.fullmatch(out.stem):
        raise UserError(f"{out}: a scenario source is NAME.toml, NAME a letter, then letters, digits, _ or - "
                        "(it names the run)")
    _refuse_to_replace(out, args.force)
    # a path to an arm file is written relative to the source, where the scenario's `arm =` is read from
    arm_entry = os.path.relpath(args.arm, out.parent) if Path(args.arm).suffix == ".toml" else None
    try:
        arm = arm_view(args.arm)
        text = scenario_text(arm, out.stem, arm_entry=arm_entry)
    except (UnknownArm, PlacementError) as err:
        raise UserError(f"--arm {args.arm}: {err}") from None
    from .files.regular import write_atomically

    write_atomically(out, lambda f: f.write(text.encode()))
    print(f"{out}: the ellipse task of the {arm.name}; ilc-fmi simulate {out} runs it")
    return 0


def _add_scenario_parser(sub):
    scenario = sub.add_parser("scenario", help="make a scenario source (scenario new)",
                              description="Make scenario sources.")
    commands = scenario.add_subparsers(dest="scenario_command", required=True, metavar="COMMAND")
    new = commands.add_parser("new", help="write a scenario source of the ellipse task for an arm",
                              description="Write a scenario source for an arm: the paper's kind of ellipse lap "
                              "placed inside the arm's limits and solved by inverse kinematics, PD gains from its "
                              "inertia and the loop's delay, a controller model 15 % light, and today's learning "
                              "law; its comments state each rule and the numbers it gave.")
    new.add_argument("--arm", required=True, help="the arm: a shipped name (ilc-fmi arms lists them), "
                     "./arms/NAME.toml, or a path to an arm file")
    new.add_argument("--out", required=True, metavar="NAME.toml", help="the source to write")
    new.add_argument("--force", action="store_true", help="replace --out if it exists")
    new.set_defaults(run=_scenario_new)


def _regress(args):
    from . import regress
    from .regress.report import ReportFolder
    from .run.results import ResultsError

    artifacts = regress.Artifacts(Path(args.build_dir))
    try:
        cases = [regress.load_case(path) for path in regress.find_cases(args.cases)]
        if args.update:
            for case in cases:
                print(regress.update_case(case, artifacts))
            return 0
        outcomes = []
        with contextlib.ExitStack() as stack:
            report_folder = None  # taken at the first failure: a run that passes writes nothing
            for case in cases:
                outcomes.append(regress.check_case(case, artifacts))
                if not outcomes[-1].passed:
                    report_folder = report_folder or stack.enter_context(ReportFolder(args.report))
                    report_folder.plot(outcomes[-1])
                print(outcomes[-1].report())
    except (regress.CaseError, ResultsError) as err:
        print(_error_line(err), file=sys.stderr)
        return 2
    failed = [o.case.name for o in outcomes if not o.passed]
    print(f"{len(outcomes) - len(failed)} of {len(outcomes)} cases passed" + (f"; failed: {', '.join(failed)}"
                                                                              if failed else ""))
    return 1 if failed else 0


def _arm_import(args):
    from .arm.urdf import NAME, UrdfError, arm_toml, read_chain
    from .files.regular import write_atomically

    if not NAME.fullmatch(args.name):
        raise UserError(f"--name {args.name}: use lower-case letters, digits and _ only")
    out = Path(args.out if args.out is not None else f"{args.name}.toml")
    if out.suffix != ".toml" or out.stem != args.name:
        raise UserError(f"{out}: an arm file is named after its arm: {args.name}.toml")
    _refuse_to_replace(out, args.force)
    try:
        chain = read_chain(args.urdf, base=args.base, tip=args.tip)
        text = arm_toml(chain, args.name, home_deg=_home_angles(args.home))
    except UrdfError as err:
        raise UserError(str(err)) from None
    if chain.locked:  # one line, however many: a URDF may hold thousands
        several = len(chain.locked) > 1
        LOG.warning(f"{args.urdf}: joint{'s' if several else ''} {names(f'{n} ({k})' for n, k in chain.locked)} "
                    f"{'are' if several else 'is'} off the chain: locked at 0, {'their' if several else 'its'} links "
                    "folded in")
    for limit, key in (("velocity", "qd_max_deg_s"), ("effort", "tau_max")):
        missing = [joint.name for joint in chain.joints if getattr(joint, limit) is None]
        if missing:
            LOG.warning(f"{args.urdf}: no {limit} limit for joint{'s' if len(missing) > 1 else ''} "
                        f"{', '.join(missing)} (0 or absent): fill in {key} in {out} before use")
    write_atomically(out, lambda f: f.write(text.encode("utf-8")))
    count = f"{len(chain.joints)} joint{'s' if len(chain.joints) > 1 else ''}"
    LOG.info(f"{out}: {count} from link {chain.base} to link {chain.tip} of {args.urdf}")
    return 0


def _home_angles(text):
    """--home's comma-separated angles in degrees, or None."""
    if text is None:
        return None
    try:
        return [float(word) for word in text.split(",")]
    except ValueError:
        raise UserError(f"--home {text}: give one angle in degrees per joint, separated by commas") from None


def _add_arm_import(arm_commands):
    """`ilc-fmi arm import`, in the `arm` group's subcommands `arm_commands`."""
    command = arm_commands.add_parser(
        "import", help="write an arm file from a serial chain of a URDF",
        description="Read the chain of revolute and continuous joints of a URDF from --base to --tip and write "
        "an arm file (convention urdf): joint origins and axes, limits, <dynamics> damping and friction, the "
        "links' inertials with the links behind fixed joints folded in (links behind joints off the chain are "
        "locked at 0 and folded in, with a warning), the tip link's origin as the tool point. Refuses mimic, "
        "prismatic, floating and planar joints on the chain, branches without --tip, and more than 12 joints.")
    command.add_argument("urdf", help="the URDF file (xacro expanded)")
    command.add_argument("--name", required=True, help="the arm's name: lower-case letters, digits and _")
    command.add_argument("--out", help="the arm file to write (default: NAME.toml)")
    command.add_argument("--base", help="the link the arm stands on (default: the URDF's root link)")
    command.add_argument("--tip", help="the link whose origin is the tool point (default: the one last link that "
                         "movable joints reach)")
    command.add_argument("--home", metavar="Q1,Q2,...", help="the home posture, one angle in degrees per joint "
                         "(default: the middle of each joint's limits, moved away from singularities; the rule is in "
                         "ilc_fmi/arm/posture.py)")
    command.add_argument("--force", action="store_true", help="replace the arm file if it exists")
    command.set_defaults(run=_arm_import)


def parser():
    from .build import BUILD_DIR

    top = argparse.ArgumentParser(prog="ilc-fmi", description=DESCRIPTION,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--build-dir", default=str(BUILD_DIR), help="where build outputs go (default: %(default)s)")
    common.add_argument("-v", "--verbose", action="store_true", help="tell more on standard error (--log-level debug)")
    common.add_argument("--log-level", choices=LOG_LEVELS, type=str.lower,
                        help="what to tell on standard error: debug, info (the default: what is built), warning "
                        "(--quiet) or error")

    build = sub.add_parser("build", parents=[common],
                           help="generate, compile and pack the FMUs and the scenario archives",
                           description="For the paper's arm and every arm a scenario names: generate the "
                           "reference (the ellipse for the iiwa), generate C code from the CasADi model "
                           "and compile <arm>.fmu (iiwa14.fmu), pack ilc_controller.fmu (Python-backed) and compile "
                           "ilc_controller_native.fmu (C), and pack each scenarios/*.toml "
                           "into scenarios/<name>.ssp. Cached: only what changed is rebuilt.")
    build.add_argument("scenarios", nargs="*", help="scenario sources to pack (default: scenarios/*.toml)")
    build.set_defaults(run=_build)

    trust = argparse.ArgumentParser(add_help=False)
    trust.add_argument("--allow-law", action="append", default=[], metavar="MODULE",
                       help="run a user's law (controller.law = \"MODULE:Class\", or one in a module below MODULE): "
                       "importing it runs its code, so a scenario's own law is refused unless you trust it here "
                       "or in ILC_FMI_TRUSTED_LAWS (comma-separated modules); repeat for more")
    scenario_help = ("a scenario: an archive (scenarios/ellipse.ssp), a source (mine.toml, packed first), or a "
                     "name (ellipse: ./ellipse.toml or .ssp if there, else the shipped one)")
    set_help = ("set a value over the scenario's, checked like the archive's: plant.NAME, controller.NAME "
                "(a vector element as controller.Kp[2], a whole vector as controller.Kp=[...]) or trials.NAME; "
                "repeat for more; ilc-fmi show lists the names")
    scenarios = sub.add_parser("scenarios", help="list the shipped scenarios and those in this folder",
                               description="List the shipped scenarios (scenarios/*.toml) and the .toml and .ssp "
                               "files in the current folder, one line each.")
    scenarios.set_defaults(run=_scenarios)

    arms = sub.add_parser("arms", help="list the shipped arms and the arm files in ./arms/",
                          description="List the arms one can name: the arm files in ./arms/ of the current folder "
                          "(which hide a shipped arm of the same name), then the shipped ones (arms/*.toml), one "
                          "line each: name, number of joints, where, and the source of its kinematics. An arm file "
                          "is TOML: its joints in modified DH, standard DH or URDF form, limits, drive data and "
                          "inertial sets, each with its source.")
    arms.set_defaults(run=_arms)

    arm = sub.add_parser("arm", help="one arm: its table, its plant FMU; an arm file from a URDF",
                         description="Work with one arm, named by a path to its file (my_arm.toml) or by a name "
                         "(panda: ./arms/panda.toml if there, else the shipped one).")
    arm_sub = arm.add_subparsers(dest="arm_command", required=True, metavar="ARM_COMMAND")
    arm_help = "an arm: a file (my_arm.toml) or a name (./arms/NAME.toml if there, else the shipped one)"
    arm_show = arm_sub.add_parser("show", help="the joint table, limits and inertial sets of an arm",
                                  description="Print an arm's joints as its file gives them (geometry in its "
                                  "convention, home posture, position, velocity and torque limits, armature, "
                                  "damping, Coulomb friction), its tool point, the source of each block and each "
                                  "inertial set (the first is the default), after checking the file.")
    arm_show.add_argument("arm", help=arm_help)
    arm_show.set_defaults(run=_arm_show)
    arm_fmu = arm_sub.add_parser("fmu", parents=[common], help="build the plant FMU of an arm",
                                 description="Build the plant FMU of an arm (Model Exchange and Co-Simulation, a "
                                 "binary per platform this machine can build, the sources and the arm file "
                                 "inside) and copy it to --out (a new file, or with --force one that exists). "
                                 "Cached by content like `ilc-fmi build`: the same arm file and toolchain give the "
                                 "same FMU at once.")
    arm_fmu.add_argument("arm", help=arm_help)
    arm_fmu.add_argument("--out", required=True, help="where the FMU goes (a .fmu file)")
    arm_fmu.add_argument("--fmi", choices=("2", "3"), default="2", help="the FMI version (default: %(default)s)")
    arm_fmu.add_argument("--force", action="store_true", help="replace --out if it exists (a regular file only)")
    arm_fmu.set_defaults(run=_arm_fmu)
    _add_arm_import(arm_sub)

    _add_scenario_parser(sub)

    show = sub.add_parser("show", parents=[common], help="list a scenario's parameters and trial settings",
                          description="List the trial settings and every parameter of both FMUs of a scenario, "
                          "a vector on one line: the value it runs with (* where the scenario sets it), unit, "
                          "range and description. These are the names --set takes (a vector's element as "
                          "NAME[i]). A pattern that matches nothing names the closest names.")
    show.add_argument("scenario", help=scenario_help)
    show.add_argument("pattern", nargs="?", help="only the names matching this glob, with or without their "
                      "plant./controller./trials. (gamma, 'K*', 'plant.payload_*')")
    show.add_argument("--json", action="store_true", help="as JSON: {name: {value, unit, min, max, description, "
                      "set}}, a vector's value as a list")
    show.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=set_help)
    show.set_defaults(run=_show)

    simulate = sub.add_parser("simulate", parents=[common, trust], help="run the learning trials of a scenario",
                              description="Run the trials of an SSP scenario with the fmpy master: trial 0 "
                              "without learning (the paper's Case I), then each trial learns from the last. "
                              "Prints the convergence table (and Table III beside the paper's, for the paper's "
                              "experiment), and writes per-trial signals (CSV), learning memories, summary.json "
                              "and plots. A source (.toml) is packed into its archive first when needed. Warns "
                              "when the RMS error grows over 2 trials running to {:g} times its lowest, or a "
                              "joint's error passes {:g} deg.".format(*_divergence_limits()))
    simulate.add_argument("scenario", help=scenario_help)
    simulate.add_argument("--trials", type=int, help="number of trials (default: the scenario's)")
    simulate.add_argument("--out", help="results folder (default: results/<scenario file name>, and with --set "
                          "results/<scenario file name>-<values set>, e.g. results/ellipse-gamma=0.8, so that a "
                          "variant never replaces the baseline; names past 40 characters end in a digest)")
    simulate.add_argument("--resume", action="store_true",
                          help="continue an interrupted run from its last complete trial")
    simulate.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=set_help)
    simulate.add_argument("--quiet", action="store_true", help="print only warnings and errors")
    simulate.add_argument("--csv", action="store_true",
                          help="write each trial's signals as CSV, every signal as text, instead of one compressed "
                          ".npz (lossless; numpy.load reads it), at 3.5 times the size")
    simulate.add_argument("--summary-only", action="store_true",
                          help="write no trial signals (nor the figures drawn from them): summary.json and the "
                          "learning memories only (ellipse: 3.3 MB instead of 19.4 MB)")
    simulate.add_argument("--fail-on-divergence", action="store_true",
                          help=f"exit with status {DIVERGED} when the run looks divergent (see above)")
    simulate.set_defaults(run=_simulate)

    sweep = sub.add_parser("sweep", parents=[common, trust],
                           help="run a scenario over a grid or a random sample of values",
                           description="Run every point of a sweep file (a base scenario and axes over the names "
                           "ilc-fmi show lists: grids, ranges, zipped axes, random samples), each point a full "
                           "run as ilc-fmi simulate --set would do it, in a folder of its own; write points.csv "
                           "(a row per point) and plots. Runs on a Dask LocalCluster, one single-threaded worker "
                           "process per core, or on the cluster at --scheduler. A point that fails is recorded "
                           "and the others go on (exit status 1 when any failed).")
    sweep.add_argument("sweep", help="the sweep file (TOML; see README, Sweeps), or a name: ./NAME.toml if there, "
                       "else a shipped sweep (ilc-fmi sweeps lists them)")
    sweep.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core; "
                       "0: run the points one after the other in this process, without Dask)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler (tcp://host:8786, tls://host:8786) whose workers have ilc-fmi "
                       "installed; it runs whatever its clients send, so use TLS across machines (see --dask-config)")
    sweep.add_argument("--dask-config", metavar="FILE",
                       help="Dask settings for this sweep (YAML, as in ~/.config/dask), such as the TLS files of "
                       "--scheduler: distributed.comm.tls.ca-file, .client.cert, .client.key")
    sweep.add_argument("--out", help="the sweep's folder (default: results/sweeps/<sweep file name>)")
    sweep.add_argument("--resume", action="store_true",
                       help="skip the points that finished with the same values and archive; continue the rest")
    sweep.add_argument("--keep-signals", action="store_true",
                       help="keep every trial's signals in the points' folders (.npz, as simulate writes them); "
                       "without it a point keeps its summary and learning memories only")
    sweep.add_argument("--fail-on-divergence", action="store_true",
                       help=f"exit with status {DIVERGED} when a point looks divergent (as simulate's)")
    sweep.set_defaults(run=_sweep)

    sweeps = sub.add_parser("sweeps", help="list the shipped sweeps",
                            description="List the example sweeps shipped with ilc-fmi, by name and the question "
                            "each asks; ilc-fmi sweep NAME runs one.")
    sweeps.set_defaults(run=_sweeps)

    analyze = sub.add_parser("analyze", parents=[common, trust], help="the trial-to-trial map: does learning converge, "
                             "and how fast", description="The trial-to-trial map Q (1 - gamma z^d T) of a "
                             "scenario's loop, by two routes: the model (the plant's, or the controller's nominal one, "
                             "linearised along the reference with CasADi, closed with the PD, the delays and the "
                             "learning update; about 3 s) and the FMUs (pulses in tau_ilc, the same seed and trial "
                             "with and without, quantisation off; 8 trials, about 13 s with the Python-backed "
                             "controller, 7 s with the native one). Prints per joint the largest gain over "
                             "frequency, the largest singular value of the MIMO map and its frequency, whether "
                             "convergence is monotonic, the per-trial factor in the reference's band and the "
                             "predicted learning curve; writes convergence_map.png.")
    analyze.add_argument("scenario", help=scenario_help)
    analyze.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=set_help)
    analyze.add_argument("--model", choices=("plant", "controller"), default="plant",
                         help="whose model the model route linearises: the plant's, the arm the trials run "
                         "(the default), or the controller's nominal model, the one a lab would have")
    analyze.add_argument("--route", choices=("both", "model", "measured"),
                         help="which routes to run (default: both; with --robust: model, and both adds the "
                         "measured route for the worst plant)")
    analyze.add_argument("--robust", action="store_true",
                         help="the model route over a set of plants around the scenario's, one change each: "
                         "payload_mass 0 and 5 kg, damping and Coulomb friction x0.8 and x1.2, input_delay 2, 3 "
                         "and 4 steps, the arm's other inertial set (--set values apply to all); prints one line "
                         "per plant, the worst (largest MIMO gain, an unstable loop above all) marked; "
                         "convergence_map.png is the worst plant's; about 6 s a plant, 1 min on ellipse")
    analyze.add_argument("--json", action="store_true", help="print the figures as JSON")
    analyze.add_argument("--out", help="where convergence_map.png goes (default: results/<scenario file name>)")
    analyze.set_defaults(run=_analyze)

    regress = sub.add_parser("regress", parents=[common], help="compare FMU outputs with the committed references",
                             description="Run regression cases (regression/cases/*.toml: the plant alone in CS and "
                             "ME, the controller alone, short closed loops) and compare the outputs with the "
                             "references in regression/references/ within each signal's tolerance tube. Exit "
                             "status: 0 all pass, 1 any fails, 2 bad input.")
    regress.add_argument("cases", nargs="*", help="case names or files (default: all of regression/cases)")
    regress.add_argument("--update", action="store_true", help="rewrite the references and say what changed")
    regress.add_argument("--report", default=str(Path("results") / "regress"),
                         help="where plots of failing cases go (default: %(default)s)")
    regress.set_defaults(run=_regress)

    return top


def main(argv=None):
    from .arm import ArmError
    from .fmu.controller.build import ControllerBuildError
    from .fmu.plant import PlantBuildError
    from .run.master import TrialFailed
    from .run.results import ResultsError
    from .scenario.ssp import ScenarioError
    from .task.reference_file import ReferenceError

    args = parser().parse_args(argv)
    _log_to_stderr(args)
    stdout = sys.stdout
    sys.stdout = EscapingStream(stdout)  # names and titles from files reach the terminal escaped
    try:
        return args.run(args)
    except (UserError, ScenarioError, ReferenceError, ResultsError, TrialFailed, PlantBuildError,
            ControllerBuildError, ArmError) as err:
        print(_error_line(err), file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (`ilc-fmi show ellipse | head`): nothing left to say
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (so that the exit's flush does not fail again)
        return 141
    except OSError as err:
        problem = err.strerror or str(err)
        print(_error_line(f"{err.filename}: {problem}" if err.filename else problem), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        again = " ".join(["ilc-fmi", *(argv if argv is not None else sys.argv[1:])])
        hint = f"; `{again} --resume` continues from the last complete trial" if args.command in \
            ("simulate", "sweep") and "--resume" not in again.split() else ""
        print(f"\nilc-fmi: interrupted{hint}", file=sys.stderr)
        return 130
    finally:
        if isinstance(sys.stdout, EscapingStream):  # not replaced by a broken pipe's os.devnull
            sys.stdout = stdout


LOG_LEVELS = ("debug", "info", "warning", "error")


class _LogLines(logging.Formatter):
    """Information as it is; a warning or an error as `ilc-fmi: warning: ...`."""

    def format(self, record):
        text = escaped(record.getMessage(), lines=True)
        return text if record.levelno < logging.WARNING else f"ilc-fmi: {record.levelname.lower()}: {text}"


def _log_to_stderr(args):
    level = getattr(args, "log_level", None) or ("debug" if getattr(args, "verbose", False) else
                                                  "warning" if getattr(args, "quiet", False) else "info")
    handler = logging.StreamHandler(sys.stderr)  # the stderr of this call (a test's capture, too)
    handler.setFormatter(_LogLines())
    LOG.handlers = [handler]
    LOG.setLevel(level.upper())
    LOG.propagate = False


def _version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ilc-fmi")
    except PackageNotFoundError:
        return "(not installed)"


def _divergence_limits():
    from .run.simulate import DIVERGENCE_BOUND_DEG, DIVERGENCE_RISE

    return DIVERGENCE_RISE, DIVERGENCE_BOUND_DEG


if __name__ == "__main__":
    sys.exit(main())
