"""Scenario archives, results folders, memories and references from outside can't be turned against the user.

Each test names the defect it pins down: an archive that would write or load files outside its
folder, a run that would delete or mix up someone's results, a path that names a device, wiring
that would run with wrong numbers, and input that would end in a traceback instead of one line.
"""

import errno
import json
import os
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scenario_builds import SHORT_SOURCE, replace_text, rewrite_member

from ilc_fmi import build
from ilc_fmi.cli import main
from ilc_fmi.files import regular as files
from ilc_fmi.fmu.controller.memory import LearningMemoryError, read_memory, write_memory
from ilc_fmi.run import results
from ilc_fmi.run.master import Master, TrialFailed
from ilc_fmi.run.results import ResultsError, RunFolder
from ilc_fmi.run.simulate import simulate
from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.scenario_source import REFERENCE
from ilc_fmi.scenario.ssp import ScenarioError
from ilc_fmi.task.reference_file import ReferenceError, read_reference

SSD = "SystemStructure.ssd"
PLANT_SSV, CONTROLLER_SSV = "resources/plant.ssv", "resources/controller.ssv"


def quiet(*_):
    pass


def tree(folder):
    """Every path below `folder`, to see that nothing was written where it should not be."""
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def refused(archive, workdir):
    with pytest.raises(ScenarioError) as err:
        load_scenario(archive, workdir)
    message = str(err.value)
    assert "\n" not in message and str(archive) in message, message
    return message


# --- 1. a component name is a name, never a path ---------------------------------------------------------------


def test_a_component_named_like_a_path_is_refused_before_anything_is_unpacked_for_it(make_short_archive,
                                                                                        tmp_path):
    evil = "../../../escaped"
    archive = rewrite_member(make_short_archive(), SSD, replace_text('"plant"', f'"{evil}"', count=-1),
                             tmp_path / "evil.ssp")
    work = tmp_path / "a" / "b" / "work"
    before = tree(tmp_path)
    assert "component name '../../../escaped' is not a name" in refused(archive, work)
    assert not (tmp_path / "escaped").exists()
    assert [p for p in tree(tmp_path) if p not in before and not p.startswith("a")] == []


def test_a_third_component_is_refused(make_short_archive, tmp_path):
    third = ('<ssd:Component name="extra" type="application/x-fmu-sharedlibrary" source="resources/iiwa14.fmu">'
             '</ssd:Component>\n    </ssd:Elements>')
    archive = rewrite_member(make_short_archive(), SSD, replace_text("</ssd:Elements>", third), tmp_path / "x.ssp")
    assert "components must be plant and controller, has ['plant', 'controller', 'extra']" in \
        refused(archive, tmp_path / "work")
    assert not (tmp_path / "work" / "fmu" / "extra").exists()


# --- 2. and 3. the results folder belongs to the scenario file and to the run that wrote it ---------------------


def test_a_system_named_like_a_path_is_refused(make_short_archive, tmp_path):
    archive = rewrite_member(make_short_archive(), SSD, replace_text('name="short"', 'name="../../victim"', count=-1),
                             tmp_path / "x.ssp")
    assert "system name '../../victim' is not a name" in refused(archive, tmp_path / "work")


def test_the_default_results_folder_is_named_after_the_archive_file(make_short_archive, tmp_path,
                                                                     monkeypatch):
    monkeypatch.chdir(tmp_path)
    original = make_short_archive()  # its system is named "short"
    copy = tmp_path / "my_copy.ssp"
    copy.write_bytes(original.read_bytes())
    summary = simulate(copy, trials=1, echo=quiet, plots=False)
    assert summary["scenario"] == "my_copy" and summary["system"] == "short"
    assert (tmp_path / "results" / "my_copy" / "summary.json").is_file()
    assert not (tmp_path / "results" / "short").exists()


def test_a_run_deletes_only_what_a_run_wrote_and_keeps_the_users_files(make_short_archive, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("notes.png", "my_data.csv", "README.txt"):
        (out / name).write_text("the user's own")
    archive = make_short_archive()
    simulate(archive, out=out, trials=2, echo=quiet)
    assert results.trial_file(out, 1).is_file()
    simulate(archive, out=out, trials=1, echo=quiet)  # a new, shorter run replaces the last one's files ...
    assert not results.trial_file(out, 1).exists() and not results.memory_path(out, 2).exists()
    for name in ("notes.png", "my_data.csv", "README.txt"):  # ... and only those
        assert (out / name).read_text() == "the user's own"
    manifest = json.loads((out / results.MANIFEST).read_text())
    assert "trial_000.npz" in manifest["files"] and "notes.png" not in manifest["files"]


def test_a_file_with_a_results_name_that_no_run_wrote_makes_the_run_refuse_the_folder(make_short_archive,
                                                                                      tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"mine": true}')
    archive = tmp_path / "alone.ssp"  # no source beside it, so the command runs it as it is
    archive.write_bytes(make_short_archive().read_bytes())
    status = main(["simulate", str(archive), "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 1 and "summary.json: not written by an ilc-fmi run" in err and "Traceback" not in err
    assert (out / "summary.json").read_text() == '{"mine": true}'


def test_a_second_run_into_a_folder_in_use_is_refused(make_short_archive, tmp_path):
    out = tmp_path / "out"
    with RunFolder(out):  # as a run in another process holds it
        with pytest.raises(ResultsError, match="another ilc-fmi run is writing here"):
            simulate(make_short_archive(), out=out, trials=1, echo=quiet, plots=False)
    simulate(make_short_archive(), out=out, trials=1, echo=quiet, plots=False)  # free again once that run ends


def test_a_lock_held_by_another_process_is_seen_and_released_when_it_dies(tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", f"""
import sys, time
from ilc_fmi.run.results import RunFolder
with RunFolder({str(out)!r}):
    print("locked", flush=True)
    time.sleep(60)
"""], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ResultsError, match="another ilc-fmi run is writing here"):
            RunFolder(out).__enter__()
    finally:
        holder.kill()
        holder.wait()
    with RunFolder(out):  # the kernel released the lock with the process
        pass


def test_the_default_folder_of_another_archive_with_the_same_name_is_not_taken_over(make_short_archive,
                                                                                     tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first, second = tmp_path / "a" / "exp.ssp", tmp_path / "b" / "exp.ssp"
    first.write_bytes(make_short_archive().read_bytes())
    second.write_bytes(first.read_bytes())
    simulate(first, trials=1, echo=quiet, plots=False)
    with pytest.raises(ResultsError, match=f"holds the results of {first}"):
        simulate(second, trials=1, echo=quiet, plots=False)
    simulate(first, trials=1, echo=quiet, plots=False)  # the same file runs again into its folder


def test_a_hand_edited_archive_beside_its_source_is_not_packed_away(tmp_path, plant_fmu, controller_fmu,
                                                                    native_controller_fmu, controller_reference):
    source = tmp_path / "exp.toml"
    source.write_text(SHORT_SOURCE)
    archive = build.build_scenario(source, tmp_path / "build", plant_fmu, controller_fmu, native_controller_fmu,
                                   controller_reference, echo=quiet)
    edited = rewrite_member(archive, CONTROLLER_SSV, replace_text('<ssv:Real value="1.0"/>', '<ssv:Real value="0.5"/>'),
                            tmp_path / "edited.ssp")
    os.replace(edited, archive)
    kept = archive.read_bytes()
    with pytest.raises(ScenarioError, match="changed since it was packed from exp.toml"):
        build.build_scenario(source, tmp_path / "build", plant_fmu, controller_fmu, native_controller_fmu,
                            controller_reference, echo=quiet)
    assert archive.read_bytes() == kept
    archive.unlink()  # deleted, it is packed again; and an archive we packed is re-packed when its source changes
    build.build_scenario(source, tmp_path / "build", plant_fmu, controller_fmu, native_controller_fmu,
                            controller_reference, echo=quiet)
    source.write_text(SHORT_SOURCE.replace("gamma = 1.0", "gamma = 0.9"))
    build.build_scenario(source, tmp_path / "build", plant_fmu, controller_fmu, native_controller_fmu,
                            controller_reference, echo=quiet)
    assert b"0.9" in zipfile.ZipFile(archive).read(CONTROLLER_SSV)


def test_build_packs_the_good_sources_and_names_each_bad_one(tmp_path, plant_fmu, controller_fmu,
                                                             controller_reference, monkeypatch):
    good, bad = tmp_path / "good.toml", tmp_path / "bad.toml"
    good.write_text(SHORT_SOURCE)
    bad.write_text(SHORT_SOURCE.replace("[trials]", "[trials]\ncuont = 2"))
    monkeypatch.setattr(build, "build_reference", lambda build_dir, echo, arm: controller_reference)
    monkeypatch.setattr(build, "build_plant_fmu", lambda build_dir, **options: plant_fmu)
    monkeypatch.setattr(build, "build_controller_fmu", lambda build_dir, reference, **options: controller_fmu)
    failed = []
    built = build.build_all(tmp_path / "build", [bad, good], echo=quiet, failed=failed)
    assert built["scenarios"] == [tmp_path / "good.ssp"] and (tmp_path / "good.ssp").is_file()
    assert len(failed) == 1 and "bad.toml: [trials]: unknown key(s) ['cuont']" in str(failed[0])


# --- 4. resume continues only the same scenario --------------------------------------------------------------------


def test_resume_refuses_a_scenario_whose_content_changed_and_says_what(make_short_archive, tmp_path):
    out = tmp_path / "out"
    simulate(make_short_archive(), out=out, trials=1, echo=quiet, plots=False)
    other = make_short_archive(SHORT_SOURCE.replace("gamma = 1.0", "gamma = 0.01"))
    with pytest.raises(ResultsError, match=r"another scenario \(controller.gamma 1.0 -> 0.01\)"):
        simulate(other, out=out, trials=2, resume=True, echo=quiet, plots=False)
    reseeded = make_short_archive(SHORT_SOURCE.replace("seed = 5", "seed = 6"))
    with pytest.raises(ResultsError, match="plant.seed 5 -> 6.*trials.seed 5 -> 6"):
        simulate(reseeded, out=out, trials=2, resume=True, echo=quiet, plots=False)
    summary = results.read_summary(out)
    assert [t["trial"] for t in summary["trials"]] == [0]  # nothing mixed in


def test_resume_refuses_a_corrupt_summary_with_one_line(make_short_archive, tmp_path, capsys):
    out = tmp_path / "out"
    archive = tmp_path / "alone.ssp"  # no source beside it, so the command runs it as it is
    archive.write_bytes(make_short_archive().read_bytes())
    simulate(archive, out=out, trials=1, echo=quiet, plots=False)
    (out / "summary.json").write_text('{"trials": [')
    status = main(["simulate", str(archive), "--out", str(out), "--resume"])
    err = capsys.readouterr().err.strip()
    assert status == 1 and err.startswith("ilc-fmi: error: ") and "summary.json: not valid JSON" in err
    assert len(err.splitlines()) == 1


# --- 5. paths that name devices, FIFOs or links -----------------------------------------------------------------


def test_a_memory_is_never_written_over_a_fifo_a_link_or_a_device(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    link = tmp_path / "link.npy"
    link.symlink_to(target)
    for path, kind in ((fifo, "FIFO"), (link, "symbolic link"), (Path("/dev/null"), "character device")):
        with pytest.raises(LearningMemoryError, match=f"is a {kind}, not a regular file: not replaced"):
            write_memory(path, np.zeros((3, 7)))
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and link.is_symlink() and target.read_text() == "keep me"
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_reading_a_device_or_a_fifo_is_refused_at_once(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    # In a child process with a timeout: a reader that blocked on the FIFO would hang the suite.
    script = f"""
from ilc_fmi.task.reference_file import read_reference, ReferenceError
from ilc_fmi.fmu.controller.memory import read_memory, LearningMemoryError
for path in ({str(fifo)!r}, "/dev/zero"):
    for read, error in ((read_reference, ReferenceError), (lambda p: read_memory(p, 10), LearningMemoryError)):
        try:
            read(path)
        except error as err:
            print(err)
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    lines = done.stdout.splitlines()
    assert done.returncode == 0 and len(lines) == 4, done.stderr
    assert all("not a regular file" in line for line in lines), lines


def test_a_memory_header_claiming_a_huge_array_is_refused_without_allocating_it(tmp_path):
    path = tmp_path / "huge.npy"
    with open(path, "wb") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (10**12, 7)})
    with pytest.raises(LearningMemoryError, match="has 1000000000000 samples, the reference has 10"):
        read_memory(path, 10)


def test_a_reference_larger_than_the_limit_is_refused(tmp_path, monkeypatch, controller_reference):
    from ilc_fmi.task import reference_file

    monkeypatch.setattr(reference_file, "MAX_BYTES", 1000)
    with pytest.raises(ReferenceError, match="larger than the 1,000 allowed"):
        read_reference(controller_reference)


def test_a_non_finite_memory_is_refused_before_it_is_written(tmp_path):
    path = tmp_path / "m.npy"
    write_memory(path, np.zeros((3, 7)))
    tau_ilc = np.zeros((3, 7))
    tau_ilc[2, 4] = np.inf
    with pytest.raises(LearningMemoryError, match="not written: non-finite value inf at sample 2, joint 5"):
        write_memory(path, tau_ilc)
    assert np.array_equal(np.load(path), np.zeros((3, 7)))


def test_results_and_memories_get_the_same_permissions(tmp_path):
    write_memory(tmp_path / "m.npy", np.zeros((3, 7)))
    with files.Folder(tmp_path) as folder:  # as a run writes its trials
        folder.write("t.csv", results.signals_writer("t.csv", np.arange(2.0),
                                                     {s: np.zeros((2, 7)) for s in results.SIGNALS}))
    umask = os.umask(0)
    os.umask(umask)
    modes = {stat.S_IMODE(os.stat(tmp_path / name).st_mode) for name in ("m.npy", "t.csv")}
    assert modes == {0o666 & ~umask}


def test_a_failed_write_names_the_file_and_leaves_nothing_behind(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("old")

    def disk_full(f):
        f.write(b"half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError) as err:
        files.write_atomically(path, disk_full)
    assert err.value.filename == str(path) and err.value.strerror == "No space left on device"
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


# --- 6. wiring that would run with wrong numbers -------------------------------------------------------------------

SELF_LOOP = ('startElement="plant" startConnector="q[1]" endElement="controller" endConnector="q[1]"',
             'startElement="controller" startConnector="tau[1]" endElement="controller" endConnector="q[1]"')
SECOND_SOURCE = ('startElement="plant" startConnector="q[2]" endElement="controller" endConnector="q[2]"',
                 'startElement="plant" startConnector="q[3]" endElement="controller" endConnector="q[1]"')
WIRING = {
    "self-loop": (SELF_LOOP, "joins 'controller' to itself"),
    "two sources": (SECOND_SOURCE, "is a second source of it (the first: plant.q[1]); an input takes exactly one"),
}


@pytest.mark.parametrize("case", WIRING)
def test_bad_wiring_is_refused(case, make_short_archive, tmp_path):
    (old, new), message = WIRING[case]
    archive = rewrite_member(make_short_archive(), SSD, replace_text(old, new), tmp_path / "wired.ssp")
    assert message in refused(archive, tmp_path / "work")


def test_a_duplicated_connection_is_refused(make_short_archive, tmp_path):
    line = '<ssd:Connection startElement="plant" startConnector="q[1]" endElement="controller" endConnector="q[1]"/>'
    archive = rewrite_member(make_short_archive(), SSD, replace_text(line, line + line), tmp_path / "twice.ssp")
    assert "appears twice; an input takes exactly one connection" in refused(archive, tmp_path / "work")


# --- 7. a controller failure at trial start is the controller's --------------------------------------------------


@pytest.fixture
def short_master(make_short_archive, tmp_path):
    scenario = load_scenario(make_short_archive(), tmp_path / "work")
    reference_path = scenario.root / REFERENCE
    with Master(scenario, read_reference(reference_path).time) as master:
        yield master, str(reference_path)


def test_a_corrupt_memory_at_trial_start_is_reported_by_the_controller(short_master, tmp_path):
    master, reference = short_master
    corrupt = tmp_path / "corrupt.npy"
    corrupt.write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(TrialFailed) as err:
        master.run_trial(1, {"reference": reference, "memory_in": str(corrupt), "memory_out": ""})
    assert f"controller: {corrupt}: not a NumPy .npy learning memory" in str(err.value), err.value


@pytest.mark.filterwarnings("ignore:overflow encountered")  # gamma tau_fb overflows: what the test is about
def test_an_absurd_gain_cannot_write_an_absurd_memory(short_master, tmp_path):
    master, reference = short_master
    master.scenario.units["controller"].parameters["gamma"] = 1e308
    memory_out = tmp_path / "m.npy"
    master.run_trial(0, {"reference": reference, "memory_out": str(memory_out)})
    tau_ilc = np.load(memory_out)  # held at the rated torque, which the controller's tau_max gives
    tau_max = np.array([master.scenario.units["controller"].parameters.get(f"tau_max[{i}]", float(
        master.scenario.units["controller"].variables[f"tau_max[{i}]"].start)) for i in range(1, 8)])
    assert np.isfinite(tau_ilc).all() and (np.abs(tau_ilc) <= tau_max).all() and np.abs(tau_ilc).max() > 0


# --- 8. an archive reaches nothing outside itself, within a byte budget -------------------------------------------


@pytest.mark.parametrize(("old", "new", "message"), [
    ('source="resources/iiwa14.fmu"', 'source="/tmp/iiwa14.fmu"', "'/tmp/iiwa14.fmu' is not a relative path"),
    ('source="resources/iiwa14.fmu"', 'source="../iiwa14.fmu"', "'../iiwa14.fmu' is not a relative path"),
    ('source="resources/plant.ssv"', 'source="../../elsewhere.ssv"', "'../../elsewhere.ssv' is not a relative path"),
])
def test_an_archive_path_leading_outside_is_refused(make_short_archive, tmp_path, old, new, message):
    (tmp_path / "iiwa14.fmu").write_bytes(b"")
    archive = rewrite_member(make_short_archive(), SSD, replace_text(old, new), tmp_path / "outside.ssp")
    assert message in refused(archive, tmp_path / "a" / "work")


def test_a_link_inside_the_archive_folder_that_leads_out_is_refused(tmp_path):
    from ilc_fmi.scenario.ssp import member_path

    root = tmp_path / "root"
    root.mkdir()
    (root / "resources").symlink_to(tmp_path)
    with pytest.raises(ScenarioError, match="leads outside the archive"):
        member_path(root, "resources/x.ssv", "here")


def test_the_fmus_in_an_archive_unpack_within_the_scenarios_byte_budget(make_short_archive, tmp_path,
                                                                        monkeypatch):
    from ilc_fmi.scenario import ssp

    archive = make_short_archive()
    with zipfile.ZipFile(archive) as z:
        archive_bytes = sum(m.file_size for m in z.infolist())
    monkeypatch.setattr(ssp, "MAX_UNPACKED_BYTES", archive_bytes + 10_000)  # the archive fits, its FMUs don't
    message = refused(archive, tmp_path / "work")
    assert "unpacks to" in message and "left for this scenario" in message and ".fmu" in message


# --- 9. and 10. one line instead of a traceback, and the smaller ones ---------------------------------------------


@pytest.mark.parametrize(("member", "old", "new", "message"), [
    (CONTROLLER_SSV, '<ssv:Real value="1.0"/>', '<ssv:String value="1.0"/>', "is String but the FMU has it as Real"),
    (SSD, 'seed="5"', 'seed="4294967301"', "seed = 4294967301 must be from 0 to 2147483647"),
    (SSD, 'seed="5"', 'seed="7"', "has seed 7 but the plant's parameter set binds seed = 5"),
    (SSD, '<?xml version=\'1.0\' encoding=\'UTF-8\'?>',
     '<?xml version=\'1.0\' encoding=\'UTF-8\'?>\n<!--' + "x" * 5000 + '-->\n<!DOCTYPE x SYSTEM "file:///etc/passwd">',
     "DTDs and entities are not allowed"),
])
def test_bad_values_and_files_in_an_archive_are_one_line(make_short_archive, tmp_path, member, old, new,
                                                         message):
    archive = rewrite_member(make_short_archive(), member, replace_text(old, new), tmp_path / "bad.ssp")
    assert message in refused(archive, tmp_path / "work")


def test_a_doctype_in_a_utf16_file_is_refused(make_short_archive, tmp_path):
    def to_utf16_with_doctype(data):
        text = data.decode().replace("encoding='UTF-8'?>", 'encoding="UTF-16"?>\n<!DOCTYPE x [<!ENTITY e "b">]>', 1)
        return text.encode("utf-16")

    archive = rewrite_member(make_short_archive(), SSD, to_utf16_with_doctype, tmp_path / "utf16.ssp")
    assert "DTDs and entities are not allowed" in refused(archive, tmp_path / "work")


def test_a_plant_whose_guid_does_not_match_its_binary_says_so(make_short_archive, tmp_path, capsys):
    def wrong_guid(fmu_bytes):
        src = tmp_path / "src.fmu"
        src.write_bytes(fmu_bytes)
        with zipfile.ZipFile(src) as z:
            guid = z.read("modelDescription.xml").decode().split('guid="')[1].split('"')[0]
        return rewrite_member(src, "modelDescription.xml", replace_text(guid, "{00000000-0000-0000-0000-000000000000}"),
                              tmp_path / "dst.fmu").read_bytes()

    archive = rewrite_member(make_short_archive(), "resources/iiwa14.fmu", wrong_guid, tmp_path / "guid.ssp")
    status = main(["simulate", str(archive), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert status == 1 and len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"{archive}:resources/iiwa14.fmu: cannot instantiate 'plant'" in err and "GUID does not match" in err


@pytest.fixture
def controller_instance(controller_fmu, controller_reference, tmp_path):
    """A controller FMU instance, initialised on the short reference, and its variables by name."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(controller_fmu)
    variables = {v.name: v for v in description.modelVariables}
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(controller_fmu, str(tmp_path / "unzipped")),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="controller")
    fmu.instantiate(loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    q_d = read_reference(controller_reference).q_d[0]
    fmu.setReal([variables[f"q[{i}]"].valueReference for i in range(1, 8)], list(q_d))
    fmu.exitInitializationMode()
    yield fmu, variables
    fmu.terminate()
    fmu.freeInstance()


def test_the_controller_refuses_unknown_value_references_and_late_parameters(controller_instance, capsys):
    from fmpy.fmi1 import FMICallException

    fmu, variables = controller_instance
    e7 = variables["e[7]"].valueReference
    before = fmu.getReal([e7])
    for vr, message in ((4294967295, "value reference 4294967295 is not a variable"),
                        (len(variables) + 5, f"value reference {len(variables) + 5} is not a variable")):
        capsys.readouterr()
        with pytest.raises(FMICallException):
            fmu.setReal([vr], [123.0])
        assert message in capsys.readouterr().out
    assert fmu.getReal([e7]) == before
    for name, message in (("Kp[1]", "Kp[1] is a fixed parameter: it can be set only before initialisation"),
                          ("tau[1]", "tau[1] is an output: it cannot be set")):
        capsys.readouterr()
        with pytest.raises(FMICallException):
            fmu.setReal([variables[name].valueReference], [1.0])
        assert message in capsys.readouterr().out
    with pytest.raises(FMICallException):
        fmu.setInteger([variables["trial"].valueReference], [3])
    fmu.setReal([variables["q[1]"].valueReference], [0.1])  # inputs can be set at any time
