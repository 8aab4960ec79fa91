"""`ilc-fmi arms`, `ilc-fmi arm show` and `ilc-fmi arm fmu`, as a user runs them in a folder of their own."""

import shutil
from pathlib import Path

from fmpy import read_model_description

from ilc_fmi.arm import load_arm
from ilc_fmi.cli import main

TWO_LINK = Path(__file__).with_name("arms") / "two_link.toml"


def test_arms_lists_the_shipped_and_the_local_ones(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "arms").mkdir()
    shutil.copy(TWO_LINK, tmp_path / "arms")
    (tmp_path / "arms" / "broken.toml").write_text('name = "broken"\n')
    assert main(["arms"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()[1:]}
    assert lines["iiwa14"].split()[1:3] == ["7", "shipped"]
    assert lines["two_link"].split()[1:3] == ["2", "arms/two_link.toml"]
    assert "not usable: arms/broken.toml: convention:" in lines["broken"]


def test_arm_show_prints_the_table_of_a_name_or_a_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["arm", "show", "iiwa14"]) == 0
    out = capsys.readouterr().out
    assert "iiwa14: KUKA LBR iiwa 14 R820, 7 joints, modified-dh" in out
    assert "inertial set drake (the default)" in out and "inertial set ifl_camp" in out
    assert main(["arm", "show", str(TWO_LINK)]) == 0
    assert "theta offset (deg)" in capsys.readouterr().out
    assert main(["arm", "show", "no_such_arm"]) == 1
    assert capsys.readouterr().err.startswith("ilc-fmi: error: no_such_arm: no such arm")


def test_arm_fmu_writes_the_plant_fmu_of_an_arm_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    build = tmp_path / "build"
    for fmi, name in (("2", "two_link.fmu"), ("3", "two_link_fmi3.fmu")):
        assert main(["arm", "fmu", str(TWO_LINK), "--out", name, "--fmi", fmi, "--build-dir", str(build)]) == 0
        md = read_model_description(name)
        assert (md.fmiVersion, md.modelName) == (f"{fmi}.0", "two_link")
        q0 = [v for v in md.modelVariables if v.name.startswith("q0")]
        starts = [float(x) for v in q0 for x in str(v.start).split()]
        assert starts == list(load_arm(TWO_LINK).home)  # the arm's home, not a reference's start
    # built apart from the FMUs `ilc-fmi build` makes for the arm, whose plant starts on their reference
    assert sorted(p.name for p in (build / "arms" / "two_link").glob("*.fmu")) == []
    assert main(["arm", "fmu", str(TWO_LINK), "--out", "two_link.zip", "--build-dir", str(build)]) == 1
    assert "must end in .fmu" in capsys.readouterr().err
