"""`ilc-fmi arms`, `ilc-fmi arm show` and `ilc-fmi arm fmu`, as a user runs them in a folder of their own."""

import errno
import os
import shutil
from pathlib import Path

import pytest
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


@pytest.fixture(scope="module")
def two_link_build(tmp_path_factory):
    """A build folder with two_link's FMU in it, so that each test below copies it and builds nothing."""
    build = tmp_path_factory.mktemp("two_link_build")
    assert main(["arm", "fmu", str(TWO_LINK), "--out", str(build / "first.fmu"), "--build-dir", str(build)]) == 0
    return build


def arm_fmu(out, build, *extra):
    return main(["arm", "fmu", str(TWO_LINK), "--out", str(out), "--build-dir", str(build), "--log-level", "warning",
                 *extra])


def one_line(capsys, status, expected):
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1 and "Traceback" not in err, err
    assert expected in err, err


def test_arm_fmu_replaces_a_file_only_with_force_and_atomically(two_link_build, tmp_path, capsys, monkeypatch):
    out = tmp_path / "mine.fmu"
    out.write_text("the user's own")
    one_line(capsys, arm_fmu(out, two_link_build), f"{out}: exists; --force replaces it")
    assert out.read_text() == "the user's own"

    def half_then_fail(source, target):  # a full disk halfway through the copy
        target.write(source.read(1000))
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(shutil, "copyfileobj", half_then_fail)
    one_line(capsys, arm_fmu(out, two_link_build, "--force"), f"{out}: No space left on device")
    assert out.read_text() == "the user's own" and sorted(p.name for p in tmp_path.iterdir()) == ["mine.fmu"]
    monkeypatch.undo()

    assert arm_fmu(out, two_link_build, "--force") == 0
    assert read_model_description(str(out)).modelName == "two_link"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.fmu"]


@pytest.mark.parametrize("kind", ["link", "fifo", "directory"])
def test_arm_fmu_writes_through_no_link_and_names_what_it_refuses(two_link_build, tmp_path, capsys, kind):
    precious, out = tmp_path / "precious.txt", tmp_path / "link.fmu"
    precious.write_text("the user's own")
    if kind == "link":
        out.symlink_to(precious)
    elif kind == "fifo":
        os.mkfifo(out)
    else:
        out.mkdir()
    one_line(capsys, arm_fmu(out, two_link_build), f"{out}: exists; --force replaces it")
    shown = {"link": "symbolic link", "fifo": "FIFO", "directory": "directory"}[kind]
    one_line(capsys, arm_fmu(out, two_link_build, "--force"), f"{out}: is a {shown}, not a regular file: not replaced")
    assert precious.read_text() == "the user's own"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.fmu", "precious.txt"]
    assert os.path.islink(out) if kind == "link" else not os.path.islink(out)


def test_an_error_without_a_file_name_has_no_empty_one(monkeypatch, capsys):
    from ilc_fmi.arm import listing

    def fail():
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(listing, "arms_text", fail)
    assert main(["arms"]) == 1
    assert capsys.readouterr().err == "ilc-fmi: error: Input/output error\n"
