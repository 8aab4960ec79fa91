"""Each shipped arm's own ellipse scenario learns with both controllers, and the native controller runs it as
the Python-backed one does, as closely as on the paper's ellipse (tests/test_native_controller_ellipse.py, which
checks the iiwa's `ellipse` so)."""

import numpy as np
import pytest
from fmpy import read_model_description
from scenario_builds import native_twin
from shipped_arms import SHIPPED
from test_native_controller_ellipse import Q_TOLERANCE, TAU_TOLERANCE

from ilc_fmi import cli
from ilc_fmi.arm import DEFAULT_ARM, load_arm
from ilc_fmi.build import SCENARIO_DIR, build_arm, build_scenario, build_task_reference
from ilc_fmi.run import results
from ilc_fmi.run.simulate import simulate

ARMS = [name for name in SHIPPED if name != DEFAULT_ARM]  # the paper's arm runs `ellipse`
QUIET = {"echo": lambda line: None, "plots": False, "compact": True}


@pytest.fixture(scope="module", params=ARMS)
def archives(request, build_dir, tmp_path_factory):
    """The arm, {"python": .ssp, "native": .ssp} of its shipped ellipse scenario (scenarios/ARM_ellipse.toml),
    and the source, FMUs and reference these were packed from."""
    name = request.param
    folder = tmp_path_factory.mktemp(f"{name}_scenario")
    source = folder / f"{name}_ellipse.toml"
    source.write_bytes((SCENARIO_DIR / source.name).read_bytes())
    arm = load_arm(name)
    quiet = QUIET["echo"]
    fmus = build_arm(build_dir, arm, quiet)
    reference = build_task_reference(source, build_dir, arm, quiet)
    assert reference is not None  # the scenario's own ellipse, not the arm's default joint motion
    packed = {}
    for implementation, path in (("python", source), ("native", native_twin(source, folder / "native"))):
        packed[implementation] = build_scenario(path, build_dir, fmus["plant"], fmus["controller"],
                                                fmus["controller_native"], reference, quiet)
    return arm, packed, (source, fmus, reference)


def test_the_arm_scenario_learns_with_both_controllers_which_agree(archives, tmp_path):
    arm, packed, _ = archives
    summaries = {implementation: simulate(archive, out=tmp_path / implementation, **QUIET)
                 for implementation, archive in packed.items()}
    rms = {implementation: [t["rms_all_deg"] for t in summary["trials"]] for implementation, summary in
           summaries.items()}
    worst = {"q": 0.0, "tau": 0.0, "tau_ilc": 0.0}
    trials = len(rms["python"])
    for k in range(trials):
        _, python = results.read_signals(tmp_path / "python" / f"trial_{k:03d}.npz")
        _, native = results.read_signals(tmp_path / "native" / f"trial_{k:03d}.npz")
        for signal in ("q", "tau"):
            worst[signal] = max(worst[signal], float(np.abs(python[signal] - native[signal]).max()))
    for k in range(1, trials):
        memory = f"tau_ilc_{k:03d}.npy"
        difference = np.abs(np.load(tmp_path / "python" / memory) - np.load(tmp_path / "native" / memory)).max()
        worst["tau_ilc"] = max(worst["tau_ilc"], float(difference))
    print(f"{arm.name}: RMS of trials 0 and 3 (deg), python {rms['python'][0]:.4f} -> {rms['python'][3]:.4f}, "
          f"native {rms['native'][0]:.4f} -> {rms['native'][3]:.4f}; native vs python: max |dq| {worst['q']:.2e} "
          f"rad, max |dtau| {worst['tau']:.2e} N.m, max |dtau_ilc| {worst['tau_ilc']:.2e} N.m")
    assert trials >= 4 and len(rms["native"]) == trials
    for implementation, values in rms.items():
        assert values[3] <= values[0] / 3, (implementation, values)
    assert worst["q"] <= Q_TOLERANCE and worst["tau"] <= TAU_TOLERANCE and worst["tau_ilc"] <= TAU_TOLERANCE, worst


@pytest.mark.parametrize("name", ARMS)
def test_the_shipped_arm_scenario_is_what_scenario_new_writes(name, tmp_path):
    written = tmp_path / f"{name}_ellipse.toml"
    assert cli.main(["scenario", "new", "--arm", name, "--out", str(written)]) == 0
    assert written.read_text() == (SCENARIO_DIR / written.name).read_text()


def test_the_controller_fmus_own_gains_track_the_arm_as_its_scenario_does(archives, build_dir, tmp_path):
    """A scenario that leaves Kp and Kd to the controller FMU's start values (as a host that sets none does)
    tracks about as the arm's scenario: those start values are the gains `scenario new` gives the arm on the
    FMU's own reference, whose postures differ from the scenario's lap (the coupling scale with them). The
    native controller FMU starts at the same values."""
    arm, packed, (source, fmus, reference) = archives
    starts = {}
    for implementation in ("controller", "controller_native"):
        variables = read_model_description(str(fmus[implementation])).modelVariables
        starts[implementation] = {v.name: float(v.start) for v in variables if v.name.startswith(("Kp[", "Kd["))}
    assert len(starts["controller"]) == 2 * arm.n and starts["controller"] == starts["controller_native"]
    lines = source.read_text().splitlines(keepends=True)
    gainless = tmp_path / f"{arm.name}_own_gains.toml"
    gainless.write_text("".join(line for line in lines if not line.startswith(("Kp =", "Kd ="))))
    assert len(gainless.read_text()) < len(source.read_text())
    own = build_scenario(gainless, build_dir, fmus["plant"], fmus["controller"], fmus["controller_native"], reference,
                         QUIET["echo"])
    first = {}
    for name, archive in (("own", own), ("scenario", packed["python"])):
        first[name] = max(simulate(archive, out=tmp_path / name, trials=1, **QUIET)["trials"][0]["max_abs_error_deg"])
    print(f"{arm.name}: max |e| of trial 0 with the FMU's own gains {first['own']:.3f} deg, with the scenario's "
          f"{first['scenario']:.3f} deg")
    assert max(first.values()) / min(first.values()) < 2.0, first
