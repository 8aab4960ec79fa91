"""What the benchmark groups share: the built scenarios, a Pinocchio model, timing, running trials."""

import importlib.util
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from ilc_fmi.arm import arm_files, load_arm
from ilc_fmi.arm.dynamics import dynamics_functions
from ilc_fmi.arm.parameters import parameter_vector
from ilc_fmi.build import BUILD_DIR, SCENARIO_DIR, build_all, build_arm
from ilc_fmi.locations import ARM_DIR
from ilc_fmi.run.master import Master
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import REFERENCE
from ilc_fmi.task.reference_file import read_reference

ROOT = Path(__file__).resolve().parents[1]  # where `python -m benchmarks...` runs


def _tests_module(name):
    """A helper module of the tests: the peers here are the ones the tests check against."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "tests" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


pinocchio_model = _tests_module("pinocchio_reference").build_model
native_twin = _tests_module("scenario_builds").native_twin  # a scenario source, run by the native controller


def built():
    """The repository's build (`ilc-fmi build`): {"reference", "plant", "plant_fmi3", "controller",
    "controller_native", "scenarios": {name: .ssp}, "native": {name: .ssp of the scenario with the native
    controller}} (the native twins of `ellipse` and `ideal`, built beside the build's other outputs)."""
    result = build_all(echo=lambda line: None)
    result["scenarios"] = {Path(a).stem: Path(a) for a in result["scenarios"]}
    build_dir = Path(result["reference"]).parent
    twins = [native_twin(SCENARIO_DIR / f"{name}.toml", build_dir / "benchmark-scenarios") for name in NATIVE_TWINS]
    result["native"] = {Path(a).stem: Path(a) for a in build_all(build_dir, twins, echo=lambda line: None)["scenarios"]}
    return result


NATIVE_TWINS = ("ellipse", "ideal")


def shipped_arms():
    """The names of the arms shipped in arms/ (not local ones)."""
    return [name for name, path in arm_files() if path.parent.resolve() == ARM_DIR.resolve()]


def trial_plant(arm):
    """The plant of an arm's benchmark trial, the one the hand-written loop computes: the arm's last inertial set
    (the iiwa's: IFL-CAMP, as in `ellipse`) with the file's armature and viscous friction (the iiwa's: the
    ellipse's), no Coulomb friction, platform, sensor or delay. The controller's nominal model is the arm's
    default set (the iiwa's: Drake), its gains trial_gains(arm)."""
    arm = load_arm(arm)
    return dict(inertial_set=list(arm.inertial_sets)[-1], armature=arm.armature.tolist(),
                damping=arm.damping.tolist())


# rad/s, damping ratio: about what the paper's gains give on the iiwa (Kp 400 N.m/rad on M_11 = 4.5 kg.m2)
TRIAL_OMEGA, TRIAL_ZETA = 10.0, 0.5


def trial_gains(arm):
    """(Kp, Kd) of an arm's benchmark trial: per joint a PD loop of TRIAL_OMEGA and TRIAL_ZETA on the plant's
    M_ii at the home posture, Kp = omega^2 M_ii, Kd = 2 zeta omega M_ii (the controller's default gains,
    tau_max / 0.8 rad, are too stiff for the light wrist of the UR5e, which has no armature)."""
    arm = load_arm(arm)
    plant = trial_plant(arm)
    p = parameter_vector(arm, plant["inertial_set"], armature=plant["armature"], damping=plant["damping"])
    inertia = np.diag(np.array(dynamics_functions(arm)["crba"](arm.home, p)))
    return (TRIAL_OMEGA**2 * inertia).tolist(), (2.0 * TRIAL_ZETA * TRIAL_OMEGA * inertia).tolist()


TRIAL_SOURCE = """name = "{name}"
arm = "{arm}"
[trials]
count = 1
seed = 1
[plant]
inertial_set = "{inertial_set}"
armature = {armature}
damping = {damping}
[controller]
implementation = "{implementation}"
Kp = {Kp}
Kd = {Kd}
"""


def trial_sources(arm, folder):
    """{controller: scenario source} of the arm's benchmark trial (trial_plant) in `folder`, on the arm's
    reference (`ilc-fmi build`'s: the iiwa's ellipse, another arm's joint motion)."""
    arm = load_arm(arm)
    sources = {}
    Kp, Kd = trial_gains(arm)
    for implementation in ("python", "native"):
        source = Path(folder) / implementation / f"{arm.name}_trial.toml"
        source.parent.mkdir(parents=True, exist_ok=True)
        source.write_text(TRIAL_SOURCE.format(name=source.stem, arm=arm.path.resolve(), implementation=implementation,
                                              Kp=Kp, Kd=Kd, **trial_plant(arm)))
        sources[implementation] = source
    return sources


def built_arm(arm, build_dir=None):
    """The arm's build (ilc_fmi.build.build_arm: "reference", "plant", "controller", ...) and its benchmark trial
    archives, "trial": {controller: .ssp}."""
    arm = load_arm(arm)
    build_dir = BUILD_DIR if build_dir is None else Path(build_dir)
    sources = trial_sources(arm, build_dir / "benchmark-scenarios" / arm.name)
    archives = {c: Path(build_all(build_dir, [source], echo=lambda line: None)["scenarios"][0])
                for c, source in sources.items()}
    return dict(build_arm(build_dir, arm, echo=lambda line: None), trial=archives)


def median_times(function, repeats):
    """Median wall time and median CPU time of this process over `repeats` calls, in seconds (on a shared
    machine the CPU time is the steadier: it leaves out the waits for a core)."""
    walls, cpus = [], []
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        function()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus)


def median_time(function, repeats):
    """Median wall time of `repeats` calls, in seconds."""
    return median_times(function, repeats)[0]


class Trials:
    """Our master on an archive, unpacked once; `run(k)` runs trial k with the memory of trial k-1."""

    def __init__(self, archive):
        self._work = tempfile.TemporaryDirectory(prefix="ilc-fmi-bench-")
        work = Path(self._work.name)
        self.scenario = load_scenario(archive, work / "unpacked")
        self.reference_path = self.scenario.root / REFERENCE
        self.reference = read_reference(self.reference_path)
        self.memory = work / "memory"
        self.memory.mkdir()
        self.master = Master(self.scenario, self.reference.time)

    def run(self, k, progress=None):
        parameters = {
            "reference": str(self.reference_path),
            "memory_in": str(self.memory / f"{k}.npy") if k > 0 else "",
            "memory_out": str(self.memory / f"{k + 1}.npy"),
        }
        return self.master.run_trial(k, parameters, progress)

    def close(self):
        self.master.close()
        self._work.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
