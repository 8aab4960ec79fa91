"""Fuzzing what a colleague hands over beside archives: arm files, URDFs and a scenario's `law`.

Seeded mutations of the shipped arm files and of example-robot-data's URDFs (hostile numbers: huge,
tiny, non-finite, 400-digit integers; names with quotes, newlines, terminal escapes and control
characters; removed, doubled and emptied blocks), and hostile `law` values. Whatever the case, the
command either succeeds, and what it wrote its own reader accepts, or exits non-zero with one line on
standard error that names the file (or the law), with no traceback and no control character; nothing
is written outside the case's own folder, and no law's module is ever imported.
"""

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from urdf_arm_model import robots_folder

from ilc_fmi.cli import main
from ilc_fmi.locations import ARM_DIR

SEED = 20261225
ARM_CASES, URDF_CASES = 240, 120
HOSTILE_NUMBERS = ["0", "-0.0", "1e308", "-1e308", "1.7e308", "5e-324", "1e-300", "nan", "inf", "-inf",
                   str(10**400), str(-10**400), "9223372036854775808", "1e29", "-1", "3.5e3"]
HOSTILE_TEXT = ['x"\\n[controller]\\nlaw = \\"venv.__main__:X\\"', "\\u0000", "\\u001b]0;owned\\u0007", "\\u009b2J",
                "a\\nb", "", "x" * 300, "\\u202e", "../../etc", "nan"]
URDF_NUMBERS = ["1e308", "-1e308", "nan", "inf", "1e-300", "0", "-1", str(10**400), "1e308 1e308 0", "0 0 0",
                "1 2", "x", ""]
URDF_NAMES = ['a"b', "a\nb", "\x1b]0;owned\x07", "", "x" * 300, "../x", "link 1"]
ROBOTS = ["ur_description/urdf/ur3_robot.urdf", "panda_description/urdf/panda.urdf",
          "xarm_description/urdf/xarm7.urdf", "ur_description/urdf/ur5_robot.urdf"]
CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def _one_line_refusal(status, err, name):
    assert status != 0
    assert err.count("\n") == 1 and err.endswith("\n"), err[:2000]
    assert "Traceback" not in err and not CONTROL.search(err), err[:2000]
    assert name in err, err[:2000]


def _files(folder):
    return sorted(p.relative_to(folder) for p in Path(folder).rglob("*"))


def _mutate_toml(rng, text):
    """One to three line-level edits of an arm file: a value replaced, a line removed or doubled."""
    lines = text.splitlines()
    for _ in range(rng.integers(1, 4)):
        i = int(rng.integers(len(lines)))
        line = lines[i]
        kind = rng.integers(5)
        if "=" in line and not line.lstrip().startswith("#") and kind < 3:
            key, _, value = line.partition("=")
            if kind == 0:
                new = HOSTILE_NUMBERS[rng.integers(len(HOSTILE_NUMBERS))]
            elif kind == 1:
                new = '"' + HOSTILE_TEXT[rng.integers(len(HOSTILE_TEXT))] + '"'
            else:  # a number inside a list, or the list emptied
                numbers = re.findall(r"-?\d+\.?\d*(?:e-?\d+)?", value)
                new = (value.replace(numbers[0], HOSTILE_NUMBERS[rng.integers(len(HOSTILE_NUMBERS))], 1)
                       if numbers else "[]")
            lines[i] = f"{key}= {new}"
        elif kind == 3:
            del lines[i]
        else:
            lines.insert(i, line)
    return "\n".join(lines) + "\n"


def _mutate_urdf(rng, text):
    """One to three edits of a URDF: an attribute's value made hostile, an element dropped or a name changed."""
    for _ in range(rng.integers(1, 4)):
        attributes = list(re.finditer(r'(xyz|rpy|value|mass|ixx|iyy|izz|ixy|lower|upper|effort|velocity|'
                                      r'damping|friction)="([^"]*)"', text))
        names = list(re.finditer(r'(name|link)="([^"]*)"', text))
        kind = rng.integers(4)
        if kind < 2 and attributes:
            m = attributes[rng.integers(len(attributes))]
            value = URDF_NUMBERS[rng.integers(len(URDF_NUMBERS))]
            text = text[:m.start(2)] + value + text[m.end(2):]
        elif kind == 2 and names:
            m = names[rng.integers(len(names))]
            value = URDF_NAMES[rng.integers(len(URDF_NAMES))].replace('"', "&quot;").replace("\n", "&#10;")
            text = text[:m.start(2)] + value + text[m.end(2):]
        else:
            elements = list(re.finditer(r"<(inertial|limit|axis|origin)\b[^>]*/>|<inertial>.*?</inertial>", text,
                                        re.S))
            if elements:
                m = elements[rng.integers(len(elements))]
                text = text[:m.start()] + text[m.end():]
    return text


@pytest.fixture(scope="module")
def shipped_arm_texts():
    return {path.stem: path.read_text() for path in sorted(ARM_DIR.glob("*.toml"))}


def test_hostile_arm_files_are_read_or_refused_in_one_line(tmp_path, monkeypatch, capsys, shipped_arm_texts):
    rng = np.random.default_rng(SEED)
    monkeypatch.chdir(tmp_path)
    names = sorted(shipped_arm_texts)
    outcomes = {"read": 0, "refused": 0}
    for case in range(ARM_CASES):
        folder = tmp_path / f"case_{case:03d}"
        folder.mkdir()
        name = names[case % len(names)]
        arm = folder / f"{name}.toml"  # an arm file's name is its file's
        arm.write_text(_mutate_toml(rng, shipped_arm_texts[name]), encoding="utf-8")
        status = main(["arm", "show", str(arm)])
        out, err = capsys.readouterr()
        if status == 0:
            outcomes["read"] += 1
            assert out and not CONTROL.search(out), out[:2000]  # a title's escape sequence is shown escaped
        else:
            outcomes["refused"] += 1
            _one_line_refusal(status, err, str(arm))
        assert _files(folder) == [Path(arm.name)]
    assert len(_files(tmp_path)) == 2 * ARM_CASES  # each case's folder and its arm file, nothing else
    assert outcomes["read"] > 0 and outcomes["refused"] > 0, outcomes
    print(f"arm files: {outcomes}")


def test_hostile_urdfs_import_to_a_file_the_reader_accepts_or_are_refused(tmp_path, monkeypatch, capsys):
    rng = np.random.default_rng(SEED + 1)
    monkeypatch.chdir(tmp_path)
    robots = robots_folder()
    sources = [(robots / relative).read_text() for relative in ROBOTS]
    outcomes = {"imported": 0, "refused": 0}
    for case in range(URDF_CASES):
        folder = tmp_path / f"case_{case:03d}"
        folder.mkdir()
        urdf = folder / "robot.urdf"
        urdf.write_text(_mutate_urdf(rng, sources[case % len(sources)]), encoding="utf-8")
        out = folder / "fuzzed.toml"  # named after its arm
        status = main(["arm", "import", str(urdf), "--name", "fuzzed", "--out", str(out)])
        _, err = capsys.readouterr()
        if status == 0:
            outcomes["imported"] += 1
            shown = main(["arm", "show", str(out)])
            refusal = capsys.readouterr().err
            if "fill in tau_max" in err:  # an effort limit the URDF lacks: the file says so, its reader names it
                _one_line_refusal(shown, refusal, ".tau_max: missing")
            else:
                assert shown == 0, refusal
            assert _files(folder) == [Path("fuzzed.toml"), Path("robot.urdf")]
        else:
            outcomes["refused"] += 1
            _one_line_refusal(status, err, str(urdf))
            assert _files(folder) == [Path("robot.urdf")]
    assert outcomes["imported"] > 0 and outcomes["refused"] > 0, outcomes
    print(f"URDFs: {outcomes}")


CANARY = '''
from pathlib import Path
Path(__file__).with_name("imported").write_text("ran")

class X:
    pass
'''
LAWS = ["canary_law:X", "canary_law.sub:X", "canary_law", ".canary_law:X", "..canary_law:X", "canary_law:",
        ":X", "canary_law:X:Y", "canary_law..sub:X", "canary law:X", "canary_law:X\n", "\x1b]0;t\x07:X",
        "c" * 500 + ":X", "canary_law:" + "X" * 500, "PD", "norm_optimal", "norm-optimal:X", "this:X",
        "antigravity:X", "venv.__main__:X", "unittest.__main__:X", "idlelib:X", "__main__:X", "sys:exit",
        "os:system", "builtins:eval", "canary_law:__class__", "\u0661:X", "canary_law:\u0661"]


def test_hostile_law_values_are_refused_before_any_import(full_build, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    package = tmp_path / "lib" / "canary_law"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text(CANARY)
    (package / "sub.py").write_text(CANARY)
    monkeypatch.syspath_prepend(str(tmp_path / "lib"))
    monkeypatch.delenv("ILC_FMI_TRUSTED_LAWS", raising=False)
    archive = Path(full_build["archive"]["ideal"])
    before = set(sys.modules)
    for i, law in enumerate(LAWS):
        out = tmp_path / f"run_{i:02d}"
        status = main(["simulate", str(archive), "--trials", "1", "--out", str(out), "--quiet", "--summary-only",
                       "--set", f"controller.law={law}"])
        _, err = capsys.readouterr()
        assert status != 0, law
        assert err.count("\n") == 1 and "Traceback" not in err and not CONTROL.search(err), (law, err[:2000])
        assert not out.exists() or _files(out) == [], (law, _files(out))
    assert not (package / "imported").exists()
    assert not {m for m in set(sys.modules) - before if m.split(".")[0] in ("canary_law", "this", "antigravity",
                                                                              "idlelib")}
    print(f"laws: {len(LAWS)} refused")
