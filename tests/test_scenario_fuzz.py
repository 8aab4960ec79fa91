"""Fuzzing the scenario loader: mutated copies of the shipped archives are loaded or refused with one line.

Every case starts from one of the shipped scenario archives and applies one seeded mutation: an
XML attribute set to a hostile value (paths that climb out, absolute paths, devices, huge or
non-numeric numbers, other components' names), an XML line dropped or doubled, bytes flipped or
cut off in a member, a zip entry renamed, dropped, doubled or turned into a link, an FMU replaced
by junk, or the archive's own bytes flipped. Whatever the case, `load_scenario` either returns a
scenario or raises ScenarioError with one line that names the archive; it never raises anything
else, and nothing is written outside the case's work folder.
"""

import re
import shutil
import stat
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ilc_fmi.scenario.scenario import load_scenario
from ilc_fmi.scenario.ssp import ScenarioError

CASES = 320
SEED = 20261216
XML_MEMBERS = ("SystemStructure.ssd", "resources/plant.ssv", "resources/controller.ssv")
FMU_MEMBERS = ("resources/iiwa14.fmu", "resources/ilc_controller.fmu")
ATTRIBUTE = re.compile(rb'(\w+)="([^"]*)"')


def hostile_values(outside):
    return [b"", b"..", b"../../../../escaped", b"../escaped.fmu", str(outside).encode(), b"/dev/zero",
            b"/dev/fd/0", b"resources/../../escaped.ssv", b"C:\\Windows\\escaped", b"a" * 3000, b"-1", b"0",
            b"1e308", b"NaN", b"-inf", b"4294967301", b"-2147483649", b"true", b"plant", b"controller",
            b"resources/iiwa14.fmu", b"resources/ilc_controller.fmu", b"resources/plant.ssv", b"q[1]", b"tau[7]",
            "r\u00e9sum\u00e9".encode(), b"x y", b"1.0", b"resources/", b"."]


def read_members(archive):
    with zipfile.ZipFile(archive) as z:
        return [(info, z.read(info)) for info in z.infolist()]


def write_members(path, members):
    """Stored, not deflated: the cases differ in content, and storing keeps the suite quick."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        for info, data in members:
            copy = zipfile.ZipInfo(info.filename, date_time=info.date_time)
            copy.external_attr, copy.create_system = info.external_attr, info.create_system
            z.writestr(copy, data)


def set_attribute(data, name, rng, values):
    """One occurrence of attribute `name` set to a hostile value."""
    matches = [m for m in ATTRIBUTE.finditer(data) if m.group(1) == name]
    match = matches[rng.integers(len(matches))]
    value = values[rng.integers(len(values))]
    return data[:match.start(2)] + value + data[match.end(2):], f"attribute {name.decode()}={value[:40]!r}"


def mutate_xml(data, rng, values):
    kind = rng.integers(4)
    if kind == 0:
        names = sorted({m.group(1) for m in ATTRIBUTE.finditer(data)})
        return set_attribute(data, names[rng.integers(len(names))], rng, values)
    lines = data.split(b"\n")
    i = int(rng.integers(len(lines)))
    if kind == 1:
        return b"\n".join(lines[:i] + lines[i + 1:]), f"line {i} dropped"
    if kind == 2:
        return b"\n".join(lines[:i + 1] + lines[i:]), f"line {i} doubled"
    flipped = bytearray(data)
    for at in rng.integers(len(data), size=int(rng.integers(1, 8))):
        flipped[at] = int(rng.integers(256))
    return bytes(flipped), "bytes flipped"


def edit_fmu(data, edit, scratch):
    """The FMU `data` with its modelDescription.xml replaced by edit(bytes) -> (bytes, what)."""
    (scratch / "in.zip").write_bytes(data)
    out, what = [], ""
    for info, content in read_members(scratch / "in.zip"):
        if info.filename == "modelDescription.xml":
            content, what = edit(content)
        out.append((info, content))
    write_members(scratch / "out.zip", out)
    return (scratch / "out.zip").read_bytes(), f"modelDescription.xml: {what}"


def mutate_fmu(data, rng, values, scratch):
    """The FMU's own modelDescription.xml mutated, or the FMU cut short or replaced by junk."""
    kind = rng.integers(4)
    if kind == 0:
        return data[: int(rng.integers(len(data)))], "FMU cut short"
    if kind == 1:
        return rng.bytes(int(rng.integers(1, 5000))), "FMU replaced by junk"
    return edit_fmu(data, lambda xml: mutate_xml(xml, rng, values), scratch)


def replace_member(members, name, data):
    i = [info.filename for info, _ in members].index(name)
    return members[:i] + [(members[i][0], data)] + members[i + 1:]


def attribute_targets(members, scratch):
    """Every (member, attribute name) of the XML files, the FMUs' model descriptions included."""
    targets = []
    for info, data in members:
        if info.filename in XML_MEMBERS:
            targets += [(info.filename, n) for n in sorted({m.group(1) for m in ATTRIBUTE.finditer(data)})]
        elif info.filename in FMU_MEMBERS:
            (scratch / "in.zip").write_bytes(data)
            xml = dict((i.filename, d) for i, d in read_members(scratch / "in.zip"))["modelDescription.xml"]
            targets += [(info.filename, n) for n in sorted({m.group(1) for m in ATTRIBUTE.finditer(xml)})]
    return targets


def mutate_attribute(members, target, rng, values, scratch):
    """Attribute `target` = (member, name) set to a hostile value: (members, what was done)."""
    member, name = target
    data = dict((info.filename, d) for info, d in members)[member]
    if member in FMU_MEMBERS:
        data, what = edit_fmu(data, lambda xml: set_attribute(xml, name, rng, values), scratch)
    else:
        data, what = set_attribute(data, name, rng, values)
    return replace_member(members, member, data), f"{member}: {what}"


def mutate(members, rng, values, scratch):
    """One random mutation of the archive's members: (members, what was done)."""
    kind = rng.integers(7)
    names = [info.filename for info, _ in members]
    if kind == 0:
        member = XML_MEMBERS[rng.integers(len(XML_MEMBERS))]
        data, what = mutate_xml(members[names.index(member)][1], rng, values)
        return replace_member(members, member, data), f"{member}: {what}"
    if kind == 1:
        member = FMU_MEMBERS[rng.integers(len(FMU_MEMBERS))]
        data, what = mutate_fmu(members[names.index(member)][1], rng, values, scratch)
        return replace_member(members, member, data), f"{member}: {what}"
    i = int(rng.integers(len(members)))
    info, data = members[i]
    if kind == 2:  # an entry renamed
        value = values[rng.integers(len(values))].decode("utf-8", "replace") or "empty"
        renamed = zipfile.ZipInfo(value, date_time=info.date_time)
        return members[:i] + [(renamed, data)] + members[i + 1:], f"entry {info.filename} renamed {value[:40]!r}"
    if kind == 3:
        return members[:i] + members[i + 1:], f"entry {info.filename} dropped"
    if kind == 4:
        return members + [(info, data[::-1])], f"entry {info.filename} doubled"
    if kind == 5:  # an entry turned into a symbolic link to somewhere outside
        link = zipfile.ZipInfo(info.filename, date_time=info.date_time)
        link.create_system, link.external_attr = 3, (stat.S_IFLNK | 0o777) << 16
        return members[:i] + [(link, b"../../../../escaped")] + members[i + 1:], f"entry {info.filename} a link"
    return members, "raw bytes"  # the written archive's bytes are flipped below


def tree(folder):
    return {str(p.relative_to(folder)) for p in Path(folder).rglob("*")}


@pytest.mark.filterwarnings("ignore:Duplicate name")  # writing a doubled zip entry is one of the mutations
def test_mutated_archives_are_loaded_or_refused_with_one_line(full_build, tmp_path):
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    outside = tmp_path / "outside_target"
    values = hostile_values(outside)
    shipped = {name: read_members(path) for name, path in sorted(full_build["archive"].items())}
    # the iiwa's scenarios: the mutations aim at the members of its archives (FMU_MEMBERS)
    shipped = {name: members for name, members in shipped.items()
               if FMU_MEMBERS[0] in {info.filename for info, _ in members}}
    targets = attribute_targets(shipped["ellipse"], scratch)
    rng = np.random.default_rng(SEED)
    cases = tmp_path / "cases" / "deep" / "er"
    cases.mkdir(parents=True)
    before = tree(tmp_path)
    outcomes = {"loaded": 0, "refused": 0}
    reasons = set()
    started = time.perf_counter()
    for case in range(CASES):
        name = list(shipped)[rng.integers(len(shipped))]
        if case % 2 == 0:  # every attribute of every file, in turn, so that none goes untried
            members, what = mutate_attribute(shipped[name], targets[case // 2 % len(targets)], rng, values, scratch)
        else:
            members, what = mutate(shipped[name], rng, values, scratch)
        archive = cases / f"{name}_{case}.ssp"
        write_members(archive, members)
        if what == "raw bytes":
            raw = bytearray(archive.read_bytes())
            for at in rng.integers(len(raw), size=int(rng.integers(1, 16))):
                raw[at] = int(rng.integers(256))
            archive.write_bytes(bytes(raw))
        work = cases / f"work_{case}"
        label = f"case {case} ({name}: {what})"
        try:
            load_scenario(archive, work)
            outcomes["loaded"] += 1
        except ScenarioError as err:
            message = str(err)
            assert "\n" not in message and message.startswith(str(archive)), f"{label}: {message!r}"
            outcomes["refused"] += 1
            reasons.add(re.sub(r"\d+|'[^']*'", "#", message[len(str(archive)):])[:60])
        except Exception as err:  # anything else is a bug: a traceback for the user
            pytest.fail(f"{label}: {type(err).__name__}: {err}")
        own = (str(work.relative_to(tmp_path)), str(archive.relative_to(tmp_path)), "scratch")
        escaped = {p for p in tree(tmp_path) - before if not p.startswith(own)}
        assert not escaped and not outside.exists(), f"{label} wrote outside its folder: {sorted(escaped)}"
        shutil.rmtree(work, ignore_errors=True)
        archive.unlink()
    elapsed = time.perf_counter() - started
    print(f"\nfuzz: {CASES} cases in {elapsed:.1f} s ({len(targets)} attributes in turn): {outcomes['loaded']} "
          f"loaded, {outcomes['refused']} refused for {len(reasons)} different reasons")
    assert outcomes["loaded"] > 0 and outcomes["refused"] > CASES // 2 and len(reasons) > 20
