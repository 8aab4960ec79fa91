"""What the benchmark groups share: the built scenarios, a Pinocchio model, timing, running trials."""

import importlib.util
import statistics
import tempfile
import time
from pathlib import Path

from ilc_fmi.build import SCENARIO_DIR, build_all
from ilc_fmi.master import Master
from ilc_fmi.reference_file import read_reference
from ilc_fmi.scenario import load_scenario
from ilc_fmi.scenario_source import REFERENCE

# The ellipse scenario's plant, for the peers that do without FMUs.
ELLIPSE_PLANT = dict(armature=[3.4, 3.4, 3.4, 3.4, 1.3, 1.2, 1.2], damping=[0.5] * 7)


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


def median_time(function, repeats):
    """Median wall time of `repeats` calls, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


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
