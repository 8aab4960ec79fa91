"""One arm's reference and FMUs built into an empty folder with an empty library cache (cold), then again with
nothing changed (cached): seconds and sizes per part, as JSON on the last line. A process of its own, so that
no CasADi function of the arm is made before the cold build (they are cached per arm in a process).

    python -m benchmarks.arm_build ARM FOLDER
"""

import json
import os
import sys
import time
from pathlib import Path

from ilc_fmi.arm import load_arm
from ilc_fmi.build import arm_build_dir, build_reference
from ilc_fmi.fmu.controller import build_controller_fmu, build_native_controller_fmu
from ilc_fmi.fmu.plant import build_plant_fmu
from ilc_fmi.fmu.plant.build import EDITIONS, buildable_platforms

PARTS = ("reference", "plant FMI 2.0", "plant FMI 3.0", "controller, Python-backed", "controller, native")


def _build_once(arm, build_dir):
    """{part: (seconds, path)} in the order of `ilc_fmi.build.build_arm`."""
    arm = load_arm(arm)
    folder = arm_build_dir(build_dir, arm)
    quiet = lambda message: None  # noqa: E731
    times, paths = {}, {}

    def timed(part, make):
        start = time.perf_counter()
        paths[part] = make()
        times[part] = time.perf_counter() - start

    timed("reference", lambda: build_reference(build_dir, quiet, arm))
    timed("plant FMI 2.0", lambda: build_plant_fmu(folder, progress=quiet, arm=arm))
    timed("plant FMI 3.0", lambda: build_plant_fmu(folder, fmi_version="3.0", progress=quiet, arm=arm))
    timed("controller, Python-backed",
          lambda: build_controller_fmu(folder, paths["reference"], progress=quiet, arm=arm))
    timed("controller, native",
          lambda: build_native_controller_fmu(folder, paths["reference"], progress=quiet, arm=arm))
    return times, paths


def main(arm, folder):
    folder = Path(folder)
    os.environ["ILC_FMI_CACHE"] = str(folder / "libraries")  # the compiled libraries' cache, empty
    cold, paths = _build_once(arm, folder / "build")
    cached, _ = _build_once(arm, folder / "build")
    print(json.dumps({"cold": cold, "cached": cached,
                      "sizes": {part: Path(path).stat().st_size for part, path in paths.items()},
                      "platforms": buildable_platforms(EDITIONS["2.0"])[0]}))


if __name__ == "__main__":
    main(*sys.argv[1:])
