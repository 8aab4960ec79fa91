"""Shared fixtures: the build outputs every FMU test needs, made once per test session."""

from pathlib import Path

import pytest

# The scenario builds are registered here, once: a session fixture imported into each test module would be a
# fixture of that module, built again for every module that uses it.
from scenario_builds import full_build, make_short_archive, native_archives  # noqa: F401


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("build")


@pytest.fixture(scope="session")
def controller_reference(build_dir) -> Path:
    """A short smooth reference for the controller FMU: 1 - cos swings about the home pose, 1 kHz, 0.3 s."""
    import numpy as np
    from iiwa import IIWA

    from ilc_fmi.task.reference_file import Reference, write_reference

    t = np.arange(301)[:, None] * 1e-3
    amplitude, w = np.array([0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3]), 2 * np.pi * 0.5
    reference = Reference(
        time=t[:, 0],
        q_d=IIWA.home + amplitude * (1 - np.cos(w * t)),
        qd_d=amplitude * w * np.sin(w * t),
        qdd_d=amplitude * w**2 * np.cos(w * t),
    )
    path = build_dir / "controller_reference.csv"
    write_reference(path, reference)
    return path


@pytest.fixture(scope="session")
def controller_fmu(build_dir, controller_reference) -> Path:
    """ilc_controller.fmu with the short reference bundled, in a folder of its own."""
    from ilc_fmi.fmu.controller import build_controller_fmu

    return build_controller_fmu(build_dir / "controller", controller_reference)


@pytest.fixture(scope="session")
def native_controller_fmu(build_dir, controller_reference) -> Path:
    """ilc_controller_native.fmu (the controller in C) with the short reference bundled, in a folder of its own."""
    from ilc_fmi.fmu.controller import build_native_controller_fmu

    return build_native_controller_fmu(build_dir / "native_controller", controller_reference,
                                       progress=lambda message: None)


@pytest.fixture(scope="session")
def plant_fmu(build_dir) -> Path:
    """iiwa14.fmu as `ilc-fmi arm fmu` makes it (q0 at home), built (or taken from the cache) once per session,
    in alone/: the build folder's own iiwa14.fmu, which a test's `simulate --build-dir` remakes, starts on its
    reference instead."""
    from ilc_fmi.fmu.plant import build_plant_fmu

    return build_plant_fmu(build_dir / "alone")


@pytest.fixture(scope="session")
def plant_fmu3(build_dir) -> Path:
    """iiwa14_fmi3.fmu, the FMI 3.0 edition, built (or taken from the cache) once per session, in alone/ as
    plant_fmu."""
    from ilc_fmi.fmu.plant import build_plant_fmu

    return build_plant_fmu(build_dir / "alone", fmi_version="3.0")


@pytest.fixture(scope="session")
def arm_plant_fmu(build_dir):
    """Factory: the plant FMU of a shipped arm by name, `arm_plant_fmu(name, fmi_version)`, built once per session
    in alone/ of the arm's folder of the build (as `ilc-fmi arm fmu`: q0 at home), its libraries from the build
    cache."""
    from ilc_fmi.arm import load_arm
    from ilc_fmi.build import arm_build_dir
    from ilc_fmi.fmu.plant import build_plant_fmu

    built = {}

    def make(name, fmi_version="2.0"):
        if (name, fmi_version) not in built:
            arm = load_arm(name)
            built[name, fmi_version] = build_plant_fmu(arm_build_dir(build_dir, arm) / "alone",
                                                       fmi_version=fmi_version, arm=arm, progress=lambda message: None)
        return built[name, fmi_version]

    return make


@pytest.fixture(scope="session")
def plant_unzipped(plant_fmu, tmp_path_factory) -> Path:
    """The plant FMU extracted once, for tests that load it through fmpy's low-level classes."""
    from fmpy import extract

    return Path(extract(str(plant_fmu), str(tmp_path_factory.mktemp("plant_unzipped"))))


@pytest.fixture(scope="session")
def plant_instance(plant_unzipped):
    """Factory: an initialized plant instance (`"cs"`: FMU2Slave, `"me"`: FMU2Model in continuous-time mode)
    with the given start values by variable name, and `vr`, a dict of value references by name.
    Callers free it with `terminate()` / `freeInstance()`."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave

    description = read_model_description(str(plant_unzipped))
    variables = {v.name: v for v in description.modelVariables}

    def make(kind="cs", start_values=None, name="plant", callbacks=None):
        cls = FMU2Slave if kind == "cs" else FMU2Model
        fmu = cls(guid=description.guid, unzipDirectory=str(plant_unzipped),
                  modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate(callbacks=callbacks)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for key, value in (start_values or {}).items():
            v = variables[key]
            setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean}[v.type]
            setter([v.valueReference], [value])
        fmu.exitInitializationMode()
        if kind == "me":
            fmu.newDiscreteStates()
            fmu.enterContinuousTimeMode()
        fmu.vr = {n: v.valueReference for n, v in variables.items()}
        return fmu

    return make
