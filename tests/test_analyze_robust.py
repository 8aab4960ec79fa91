"""`ilc-fmi analyze --robust`: the model route over a set of plants, the worst one marked.

Mostly on the short scenario (0.3 s of reference: the model route takes well under a second a plant),
whose own map is not monotonic (gamma 1, no Q-filter); the figures of each plant are checked against
`analyze` run on that plant's values directly. An unstable loop needs the full ellipse (9.8 s) to grow.
"""

import json
import shutil
import tempfile
from pathlib import Path

import pytest

from ilc_fmi.analysis import robust
from ilc_fmi.analysis.analyze import analyze
from ilc_fmi.analysis.analyze import plot as analyze_plot
from ilc_fmi.cli import main
from ilc_fmi.run.results import MANIFEST, RunFolder
from ilc_fmi.scenario.initial_state import joint_vector
from ilc_fmi.scenario.scenario import load_scenario

ROW_KEYS = {"name": str, "differs": dict, "stable": bool, "monotonic": bool, "per_joint_max_gain": list,
            "seconds": float}


def test_the_worst_plant_is_the_one_with_the_largest_gain(make_short_archive):
    archive = make_short_archive()
    plants = [robust.Plant("light", {"plant.payload_mass": 0.5}, {"plant.payload_mass": "0.5"}),
              robust.Plant("late", {"plant.input_delay": 3}, {"plant.input_delay": "3"})]
    found = robust.robust(archive, plants=plants)
    direct = {plant.name: analyze(archive, plant.overrides, routes=("model",))["routes"]["model"]["figures"]
              for plant in plants}
    direct[robust.NOMINAL] = analyze(archive, routes=("model",))["routes"]["model"]["figures"]
    assert [row["name"] for row in found["robust"]] == [robust.NOMINAL, "light", "late"]
    for row in found["robust"]:  # the same computation twice on one machine
        assert row["mimo_max_gain"] == pytest.approx(direct[row["name"]]["mimo_max_gain"], rel=1e-12)
        assert row["peak_frequency_hz"] == direct[row["name"]]["peak_frequency_hz"]
    largest = max(direct, key=lambda name: direct[name]["mimo_max_gain"])
    assert found["worst"]["name"] == largest
    assert found["worst"]["mimo_max_gain"] == pytest.approx(direct[largest]["mimo_max_gain"], rel=1e-12)
    # the three plants differ, or the test would not tell the worst from the first
    assert len({round(figures["mimo_max_gain"], 9) for figures in direct.values()}) == 3


def test_the_default_set_varies_payload_friction_delay_and_inertial_set_and_skips_no_change(make_short_archive):
    found = robust.robust(make_short_archive())
    names = [row["name"] for row in found["robust"]]
    # the short scenario: no payload, no communication delay, the IFL-CAMP inertials, viscous friction
    assert names == [robust.NOMINAL, "payload_mass=5", "friction x0.8", "friction x1.2", "input_delay=2",
                     "input_delay=3", "input_delay=4", "inertial_set=drake"]
    heavy = analyze(make_short_archive(), {"plant.payload_mass": "5.0"}, routes=("model",))
    row = next(row for row in found["robust"] if row["name"] == "payload_mass=5")
    assert row["mimo_max_gain"] == pytest.approx(heavy["routes"]["model"]["figures"]["mimo_max_gain"], rel=1e-12)


def test_a_delay_beyond_the_learning_shift_is_reported_not_monotonic(make_short_archive):
    """30 steps of communication delay against the controller's learning shift of 2: the map's gain grows."""
    plants = [robust.Plant("late", {"plant.input_delay": 30}, {"plant.input_delay": "30"})]
    found = robust.robust(make_short_archive(), plants=plants)
    nominal, late = found["robust"]
    assert late["stable"] is True and late["monotonic"] is False
    assert late["mimo_max_gain"] > nominal["mimo_max_gain"] and found["worst"]["name"] == "late"


def test_a_destabilising_delay_is_an_unstable_row_and_the_worst_without_a_traceback(full_build, tmp_path):
    """ellipse with four times its Kd: monotonic (about 0.79) at its own 2-step delay, an unstable loop at 30
    steps. The unstable plant ranks above any gain, and the measured route is not run on it."""
    archive = full_build["archive"]["ellipse"]
    with tempfile.TemporaryDirectory() as work:
        Kd = joint_vector(load_scenario(archive, work).units["controller"], "Kd")
    stiff = {"controller.Kd": "[" + ", ".join(repr(4.0 * float(v)) for v in Kd) + "]"}
    plants = [robust.Plant("late", {"plant.input_delay": 30}, {"plant.input_delay": "30"})]
    found = robust.robust(archive, stiff, plants=plants, measured_worst=True)
    nominal, late = found["robust"]
    assert nominal["stable"] and nominal["monotonic"]
    assert late["stable"] is False and late["monotonic"] is False and late["mimo_max_gain"] is None
    assert "unstable" in late["why"]
    assert found["worst"] == {"name": "late", "mimo_max_gain": None, "stable": False, "monotonic": False}
    assert "measured" not in found["worst_analysis"]["routes"]
    assert "late" in robust.table(found) and "an unstable loop" in robust.table(found)
    json.dumps(robust.as_json(found))
    with RunFolder(tmp_path / "out") as folder:
        assert analyze_plot(found["worst_analysis"], folder, archive).stat().st_size > 10_000
    assert json.loads((tmp_path / "out" / MANIFEST).read_text())["files"] == ["convergence_map.png"]


def test_the_cli_prints_the_set_as_json_and_exits_0(make_short_archive, tmp_path, capsys):
    # the archive alone: beside its source, the command would pack that again, on the full reference
    archive = Path(shutil.copy(make_short_archive(), tmp_path / "short.ssp"))
    assert main(["analyze", str(archive), "--robust", "--json", "--out", str(tmp_path)]) == 0
    found = json.loads(capsys.readouterr().out)
    assert {"scenario", "robust", "worst", "seconds"} <= set(found)
    assert isinstance(found["robust"], list) and len(found["robust"]) > 1
    for row in found["robust"]:
        for key, kind in ROW_KEYS.items():
            assert isinstance(row[key], kind), key
        assert isinstance(row["mimo_max_gain"], float) and isinstance(row["peak_frequency_hz"], float)
    assert isinstance(found["worst"]["name"], str) and isinstance(found["worst"]["mimo_max_gain"], float)
    gains = {row["name"]: row["mimo_max_gain"] for row in found["robust"]}
    assert found["worst"]["mimo_max_gain"] == max(gains.values()) == gains[found["worst"]["name"]]
    assert (tmp_path / "convergence_map.png").stat().st_size > 10_000

    assert main(["analyze", str(archive), "--robust", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    worst_line = next(line for line in text.splitlines() if line.startswith(" * "))
    assert found["worst"]["name"] in worst_line and f"{found['worst']['mimo_max_gain']:.3f}" in worst_line


@pytest.mark.parametrize("argv, message", [
    (["--model", "controller"], "--robust varies the plant"),
    (["--route", "measured"], "--robust runs the model route"),
    (["--set", "plant.input_delay=99"], "input_delay"),
])
def test_the_cli_refuses_what_the_set_cannot_do_in_one_line(make_short_archive, capsys, argv, message, tmp_path,
                                                            monkeypatch):
    monkeypatch.chdir(tmp_path)  # analyze takes results/<scenario> of the current folder: not the checkout's
    assert main(["analyze", str(make_short_archive()), "--robust", "--json", *argv]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("ilc-fmi: error: ") and message in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
