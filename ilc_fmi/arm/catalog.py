"""Which arms there are, and the arm a name or a path stands for: `load_arm("iiwa14")`.

An arm is named on the command line and in a scenario (`arm = "panda"`) by a path to its file
(`my_arm.toml`) or by a name: `NAME` is `./arms/NAME.toml` when there, else the shipped `arms/NAME.toml`.
Arms are cached by the content of their file: the same bytes give the same Arm object, so that the CasADi
functions made for an arm are made once.
"""

import hashlib
from pathlib import Path

from ..files.regular import read_regular_file
from ..files.toml_file import parse_toml
from ..locations import ARM_DIR
from .description import MAX_ARM_BYTES, Arm, ArmError, check_arm

DEFAULT_ARM = "iiwa14"  # the paper's arm: what a scenario without `arm =` runs
LOCAL_DIR = Path("arms")
_BY_DIGEST: dict[str, Arm] = {}


def find_arm(argument) -> Path:
    """The arm file that `argument` (a name or a path) names."""
    path = Path(argument)
    if path.suffix == ".toml" or len(path.parts) != 1:
        if not path.is_file():
            raise ArmError(f"{argument}: no such arm file")
        return path
    for candidate in (LOCAL_DIR / f"{argument}.toml", ARM_DIR / f"{argument}.toml"):
        if candidate.is_file():
            return candidate
    names = ", ".join(name for name, _ in arm_files()) or "none"
    raise ArmError(f"{argument}: no such arm in ./arms/ or among the shipped ones ({names})")


def arm_from_bytes(data: bytes, path) -> Arm:
    """The arm of the file content `data` (named `path` in messages), cached by content."""
    digest = hashlib.sha256(data).hexdigest()
    if digest not in _BY_DIGEST:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as err:
            raise ArmError(f"{path}: not UTF-8 text ({err.reason} at byte {err.start})") from None
        _BY_DIGEST[digest] = check_arm(path, parse_toml(text, path, ArmError), data)
    return _BY_DIGEST[digest]


def load_arm(name_or_path=DEFAULT_ARM) -> Arm:
    """The arm a name (`iiwa14`: ./arms/iiwa14.toml, else the shipped one) or a path names, read and checked;
    an Arm passes through."""
    if isinstance(name_or_path, Arm):
        return name_or_path
    path = find_arm(name_or_path)
    try:
        data = read_regular_file(path, MAX_ARM_BYTES)
    except OSError as err:
        raise ArmError(f"{path}: cannot read: {err.strerror}") from None
    arm = arm_from_bytes(data, path)
    if arm.name != path.stem:  # the name finds the file: `panda` is arms/panda.toml
        raise ArmError(f"{path}: name: must equal the file's name {path.stem!r}, has {arm.name!r}")
    return arm


def arm_files():
    """(name, path) of every arm one can name here: the local ./arms/*.toml first, then the shipped ones they
    do not hide."""
    found = {}
    for folder in (LOCAL_DIR, ARM_DIR):
        if folder.is_dir():
            for path in sorted(folder.glob("*.toml")):
                found.setdefault(path.stem, path)
    return sorted(found.items())
