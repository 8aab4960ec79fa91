"""Bad input to `ilc-fmi simulate`: a one-line error naming the file and the problem, exit 1, no traceback."""

import zipfile

import pytest
from scenario_builds import SHORT_SOURCE, replace_text, rewrite_member

from ilc_fmi.cli import main
from ilc_fmi.run import results
from ilc_fmi.scenario.scenario_source import build_scenario
from ilc_fmi.scenario.ssp import ScenarioError


def simulate_error(capsys, archive, out):
    status = main(["simulate", str(archive), "--out", str(out)])
    captured = capsys.readouterr()
    assert status == 1
    # warnings (a run that looks divergent) may come first; the error itself is one line
    lines = [line for line in captured.err.splitlines() if line.strip() and not line.startswith("ilc-fmi: warning: ")]
    assert len(lines) == 1 and lines[0].startswith("ilc-fmi: error: "), captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


SSD = "SystemStructure.ssd"
EDITS = {
    "xsd violation": (SSD, replace_text(' endConnector="tau[1]"', ""), "violates the SSP 1.0 schema"),
    "malformed xml": (SSD, lambda data: data[: len(data) // 2], "not well-formed XML"),
    "dtd": (SSD, replace_text("<ssd:SystemStructureDescription",
                              '<!DOCTYPE x [<!ENTITY a "b">]><ssd:SystemStructureDescription'),
            "DTDs and entities are not allowed"),
    "unknown variable": (SSD, replace_text('endElement="plant" endConnector="tau[1]"',
                                           'endElement="plant" endConnector="tau[9]"'), "'tau[9]' does not exist"),
    "wrong causality": (SSD, replace_text(
        'startElement="controller" startConnector="tau[1]" endElement="plant" endConnector="tau[1]"',
        'startElement="plant" startConnector="tau[1]" endElement="controller" endConnector="tau[1]"'),
        "must run from an output to an input"),
    "missing fmu": ("resources/iiwa14.fmu", lambda data: None, "FMU resources/iiwa14.fmu is missing"),
    "negative gain": ("resources/controller.ssv", replace_text('name="Kp[2]">\n      <ssv:Real value="250.0"',
                                                               'name="Kp[2]">\n      <ssv:Real value="-250.0"'),
                      "'Kp[2]' = -250.0 is below its minimum 0"),
    "nan gain": ("resources/controller.ssv", replace_text('<ssv:Real value="1.0"/>', '<ssv:Real value="NaN"/>'),
                 "is not finite"),
    "unknown parameter": ("resources/plant.ssv", replace_text('name="seed"', 'name="sede"'), "has no variable 'sede'"),
    "short reference": ("resources/reference.csv", lambda data: b"\n".join(data.split(b"\n")[:-20]) + b"\n",
                        "the reference ends at"),
}


@pytest.mark.parametrize("case", EDITS)
def test_a_broken_archive_is_refused_with_one_line(case, make_short_archive, tmp_path, capsys):
    member, edit, message = EDITS[case]
    broken = rewrite_member(make_short_archive(), member, edit, tmp_path / "broken.ssp")
    line = simulate_error(capsys, broken, tmp_path / "out")
    assert message in line and "broken.ssp" in line, line
    assert not (tmp_path / "out" / "summary.json").exists()


def test_missing_archive(tmp_path, capsys):
    assert "none.ssp: no such scenario (no none.ssp, and no none.toml" in simulate_error(capsys, tmp_path / "none.ssp",
                                                                                  tmp_path / "out")


def test_not_an_archive(tmp_path, capsys):
    (tmp_path / "junk.ssp").write_text("not a zip")
    assert "not a readable SSP (zip) archive" in simulate_error(capsys, tmp_path / "junk.ssp", tmp_path / "out")


@pytest.mark.parametrize("name, message", [("../escape.txt", "points outside the archive"),
                                           ("/etc/absolute", "points outside the archive"),
                                           ("resources/x.txt", "no SystemStructure.ssd at the root")])
def test_unsafe_or_incomplete_zip(tmp_path, capsys, name, message):
    archive = tmp_path / "evil.ssp"
    with zipfile.ZipFile(archive, "w") as z:
        if name != "resources/x.txt":
            z.writestr("SystemStructure.ssd", "<x/>")
        z.writestr(name, "x")
    assert message in simulate_error(capsys, archive, tmp_path / "out")
    assert not (tmp_path / "escape.txt").exists()


def test_a_diverging_trial_stops_cleanly_and_keeps_earlier_trials(make_short_archive, tmp_path, capsys):
    # An absurd learning gain with the learned torque's bound lifted far above the rating: trial 1 feeds
    # 10^4 times the feedback forward and the arm runs away. (Within the rated torque it would not.)
    absurd = "gamma = 10000.0\ntau_max = [1e9, 1e9, 1e9, 1e9, 1e9, 1e9, 1e9]"
    archive = make_short_archive(SHORT_SOURCE.replace("gamma = 1.0", absurd), name="diverging")
    renamed = archive.rename(tmp_path / "diverging.ssp")  # no source beside it: simulate runs it as it is
    line = simulate_error(capsys, renamed, tmp_path / "out")
    failed = int(line.split("trial ")[1].split()[0])
    assert failed >= 1 and "stopped at t = " in line and "plant: fmi2DoStep: " in line, line
    summary = results.read_summary(tmp_path / "out")
    assert [t["trial"] for t in summary["trials"]] == list(range(failed))
    assert f"trial {failed}" in summary["stopped"]
    assert all(results.trial_file(tmp_path / "out", k).is_file() for k in range(failed))
    assert not results.trial_file(tmp_path / "out", failed).exists()


@pytest.mark.parametrize("edit, message", [
    (("Kp = [300", "Kq = [300"), "'Kq[1]' is not a parameter"),
    (("gamma = 1.0", "gamma = [1.0, 2.0]"), "a list needs 7 values"),
    (("inertial_set = \"ifl_camp\"", "inertial_set = \"unknown\""), "unknown inertial set 'unknown'"),
    (("[trials]", "[trails]"), "unknown section(s) ['trails']"),
    (("gamma = 1.0", 'gamma = "high"'), "'gamma' needs a Real value, has 'high'"),
    (("gamma = 1.0", "gamma = true"), "'gamma' needs a Real value, has True"),
    (("count = 3", "count = 3 3"), "not valid TOML"),
    # values that used to pass packing and fail only at simulate, or end in a traceback
    (("[trials]", "[trials]\ncuont = 2"), "[trials]: unknown key(s) ['cuont']"),
    (("[trials]\ncount = 3\nseed = 5\n", "trials = 3\n[_]\n"), "unknown section(s) ['_']"),
    (("[trials]\ncount = 3\nseed = 5\n", "trials = 3\n"), "trials must be a table ([trials]), has 3"),
    (("count = 3", "count = 0"), "[trials]: count = 0 must be from 1 to"),
    (("count = 3", "count = 2.5"), "[trials]: count = 2.5 is not an integer"),
    (("seed = 5", "seed = -1"), "[trials]: seed = -1 must be from 0"),
    (("[trials]", "[trials]\nfloor = 1"), "[trials]: floor = 1 is not true or false"),
    (("seed = 5", "seed = 4294967301"), "[trials]: seed = 4294967301 must be from 0 to 2147483647"),
    (("[plant]", '[plant]\ninitial_offset_deg = "abc"'), "initial_offset_deg: needs a list of 7 finite numbers"),
    (("[plant]", "[plant]\nn_substeps = 0"), "'n_substeps' = 0 is below its minimum 1"),
    # a named value wins over the set, wherever it stands, so its range is checked
    (("[plant]", "[plant]\nmass = [-1, 1, 1, 1, 1, 1, 1]"), "'mass[1]' = -1.0 is below its minimum 0"),
    (("[plant]", "[plant]\nseed = 3"), "[plant].seed: the seed is a trial setting"),
    (('inertial_set = "ifl_camp"', "inertial_set = 3"), "inertial_set: names an inertial set, has 3"),
    (('name = "short"', 'name = "../../x"'), "name '../../x' is not a name"),
    (("[controller]", '[controller]\nimplementation = "c"'), "[controller].implementation: is 'c'; one of 'python'"),
    # given no native controller FMU to pack
    (("[controller]", '[controller]\nimplementation = "native"'), "needs ilc_controller_native.fmu"),
])
def test_a_bad_scenario_source_names_file_and_key(tmp_path, plant_fmu, controller_fmu, controller_reference,
                                                  edit, message):
    source = tmp_path / "bad.toml"
    source.write_text(SHORT_SOURCE.replace(*edit))
    with pytest.raises(ScenarioError) as err:
        build_scenario(source, plant_fmu, controller_fmu, controller_reference, tmp_path / "bad.ssp")
    assert str(source) in str(err.value) and message in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "bad.ssp").exists()


def test_an_archive_that_unpacks_too_large_is_refused(make_short_archive, tmp_path, monkeypatch):
    from ilc_fmi.scenario import ssp

    monkeypatch.setattr(ssp, "MAX_UNPACKED_BYTES", 50_000)  # the plant FMU alone is larger
    with pytest.raises(ScenarioError, match="bytes, more than the 50,000 allowed"):
        ssp.unpack_archive(make_short_archive(), tmp_path / "out")
    assert not (tmp_path / "out").exists()
