"""Run the benchmarks: `python -m benchmarks [GROUP ...] [--arm ARM ...] [--quick]` from the repository's root.

Groups: dynamics, trial, scaling, build, platforms, learning, sweep, norm_optimal, joints, urdf_import (default:
all, about 25 minutes). Builds what the scenarios need first (`ilc-fmi build`). With `--arm` (a shipped name, a path, or
`all` for every shipped arm) the groups dynamics, trial and build run on each arm given (trial: the arm's
benchmark trial, `common.trial_plant`; build: the arm's FMUs), then a table sums the arms up. Prints figures and
ratios against peers measured in the same run, as Markdown tables; asserts nothing about time.
"""

import argparse
import functools
import os
import platform
from importlib.metadata import version

from ilc_fmi.arm import load_arm

from . import (
    build,
    dynamics,
    joints,
    learning,
    norm_optimal,
    platforms,
    python_loop,
    scaling,
    sweep,
    trial,
    urdf_import,
)
from .common import NATIVE_TWINS, built, built_arm, shipped_arms

GROUPS = ("dynamics", "trial", "scaling", "build", "platforms", "learning", "sweep", "norm_optimal", "joints",
          "urdf_import")
ARM_GROUPS = ("dynamics", "trial", "build")


def machine():
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    packages = ", ".join(f"{name} {version(name)}" for name in ("numpy", "fmpy", "pythonfmu", "libcosimpy", "pin"))
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return (f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}; "
            f"Python {platform.python_version()}; {packages}; load average at start {load}")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    parser.add_argument("groups", nargs="*", metavar="GROUP", help=f"one of {', '.join(GROUPS)} (default: all)")
    parser.add_argument("--quick", action="store_true",
                        help="smaller sizes (1000 states, x1 and x4, up to 5 trials; no first-time zig build) "
                             "for a quick look")
    parser.add_argument("--arm", action="append", metavar="ARM",
                        help=f"run {', '.join(ARM_GROUPS)} on this arm (repeatable; `all`: every shipped arm)")
    args = parser.parse_args(argv)
    unknown = set(args.groups) - set(GROUPS)
    if unknown:
        parser.error(f"unknown group {', '.join(sorted(unknown))}; choose from {', '.join(GROUPS)}")
    if args.arm:
        arms = list(dict.fromkeys(name for arm in args.arm for name in (shipped_arms() if arm == "all" else [arm])))
        groups = [g for g in args.groups or ARM_GROUPS if g in ARM_GROUPS]
        if set(args.groups) - set(ARM_GROUPS):
            parser.error(f"--arm runs the groups {', '.join(ARM_GROUPS)} only")
        print(f"machine: {machine()}\n")
        per_arm(arms, groups, args.quick)
        return
    groups = args.groups or GROUPS
    print(f"machine: {machine()}\n")
    if "urdf_import" in groups:  # needs no build
        urdf_import.run(sizes=tuple(n // 4 for n in urdf_import.SIZES) if args.quick else urdf_import.SIZES,
                        rounds=1 if args.quick else 3)
        if set(groups) == {"urdf_import"}:
            return
    result = built()
    archive = result["scenarios"]["ellipse"]
    if "dynamics" in groups:
        dynamics.run(result["plant"], count=1000 if args.quick else 10_000)
    if "trial" in groups:
        archives = {(name, controller): result["scenarios" if controller == "python" else "native"][name]
                    for name in NATIVE_TWINS for controller in trial.CONTROLLERS}
        trial.run(archives, repeats=1 if args.quick else 3)
    if "scaling" in groups:
        scaling.run(result, lengths=(1, 4) if args.quick else (1, 4, 16),
                    trial_counts=(1, 5) if args.quick else (1, 10, 50))
    if "build" in groups:
        build.run(archive, trials=5 if args.quick else 50)
    if "platforms" in groups:
        platforms.run(result, first=not args.quick)
    if "learning" in groups:
        learning.run(result["scenarios"], result["native"], trials=10 if args.quick else 100)
    if "sweep" in groups:
        sweep.run(archive, rounds=2 if args.quick else 3)
    if "norm_optimal" in groups:
        norm_optimal.run(result["scenarios"], result["native"], trials=10 if args.quick else 30,
                         repeats=1 if args.quick else 3)
    if "joints" in groups:
        joints.run(joints=(2, 7) if args.quick else joints.JOINTS, count=1000 if args.quick else 10_000,
                   rounds=1 if args.quick else 3)
    print(f"load average at the end {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def per_arm(arms, groups, quick):
    """The groups of ARM_GROUPS on each arm, then a table of all arms' figures side by side."""
    figures = {arm: {} for arm in arms}
    for arm in arms:
        result = built_arm(arm)
        name = load_arm(arm).name
        if "dynamics" in groups:
            figures[arm]["dynamics"] = dynamics.run(result["plant"], count=1000 if quick else 10_000, arm=arm)
        if "trial" in groups:
            archives = {(f"{name}_trial", c): result["trial"][c] for c in trial.CONTROLLERS}
            figures[arm]["trial"] = trial.run(archives, repeats=1 if quick else 3,
                                              loop=functools.partial(python_loop.run_trial, arm=arm))[f"{name}_trial"]
    if "build" in groups:
        for arm, f in build.run_arms(arms).items():
            figures[arm]["build"] = f
    summary(figures)
    print(f"load average at the end {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def summary(figures):
    """One row per arm: what each group measured, with its peer from the same run."""
    print("## The arms side by side")
    print("| arm | joints | FD: C loop, Pinocchio, ratio | RNEA: C loop, Pinocchio, ratio | FMUs built: cold, cached "
          "| trial, wall: native controller (later, median), hand-written loop, ratio | the same, CPU time |")
    print("|---|---:|---|---|---|---|---|")
    for arm, f in figures.items():
        cells = [load_arm(arm).name, str(load_arm(arm).n)]
        for key in ("aba", "rnea"):
            if "dynamics" in f:
                c_loop, _, pin_call, _ = f["dynamics"][key]
                cells.append(f"{c_loop:.0f} ns, {pin_call:.0f} ns, {pin_call / c_loop:.2f}")
            else:
                cells.append("-")
        if "build" in f:
            cells.append(f"{sum(f['build']['cold'].values()):.1f} s, {sum(f['build']['cached'].values()):.2f} s")
        else:
            cells.append("-")
        if "trial" in f:
            for ours, loop in ((f["trial"]["measured"]["native"]["ours"], f["trial"]["python"]),
                               (f["trial"]["measured"]["native"]["ours_cpu"], f["trial"]["python_cpu"])):
                cells.append(f"{ours:.3f} s, {loop:.3f} s, {ours / loop:.2f}")
        else:
            cells += ["-", "-"]
        print("| " + " | ".join(cells) + " |")
    print("")


if __name__ == "__main__":
    main()
