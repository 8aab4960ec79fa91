"""The scenario builds the tests share (registered as fixtures in conftest.py) and helpers to alter archives."""

import shutil
import zipfile
from pathlib import Path

import pytest

from ilc_fmi.build import SCENARIO_DIR, build_all
from ilc_fmi.scenario.scenario_source import build_scenario

# A scenario on the short reference of the controller tests (0.3 s): the ellipse's mismatch, no disturbance.
SHORT_SOURCE = """
name = "short"
[trials]
count = 3
seed = 5
[plant]
inertial_set = "ifl_camp"
armature = [3.4, 3.4, 3.4, 3.4, 1.3, 1.2, 1.2]
damping = [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
platform_accel_rms = 0.1
[controller]
nominal_set = "drake"
Kp = [300, 250, 200, 150, 50, 40, 20]
Kd = [78, 80, 58, 50, 16, 14, 10]
gamma = 1.0
"""


@pytest.fixture(scope="session")
def full_build(tmp_path_factory):
    """The repository's scenarios with the real ellipse reference, built into a temporary folder."""
    root = tmp_path_factory.mktemp("scenarios")
    sources = []
    for source in sorted(SCENARIO_DIR.glob("*.toml")):
        sources.append(root / source.name)
        shutil.copy(source, sources[-1])
    built = build_all(root / "build", sources, echo=lambda line: None)
    built["archive"] = {Path(a).stem: a for a in built["scenarios"]}
    return built


def native_twin(source, folder):
    """A copy of a scenario source, in `folder`, that runs the native controller."""
    text = Path(source).read_text()
    if text.count("\n[controller]\n") != 1:
        raise ValueError(f"{source}: expected one [controller] table")
    Path(folder).mkdir(parents=True, exist_ok=True)
    twin = Path(folder) / Path(source).name
    twin.write_text(text.replace("\n[controller]\n", '\n[controller]\nimplementation = "native"\n'))
    return twin


@pytest.fixture(scope="session")
def native_archives(full_build, tmp_path_factory):
    """`ellipse` and `ideal` with the native controller: {name: .ssp}, built with full_build's FMUs."""
    folder = tmp_path_factory.mktemp("native_scenarios")
    twins = [native_twin(SCENARIO_DIR / f"{name}.toml", folder) for name in ("ellipse", "ideal")]
    built = build_all(Path(full_build["reference"]).parent, twins, echo=lambda line: None)
    return {Path(a).stem: a for a in built["scenarios"]}


@pytest.fixture(scope="session")
def make_short_archive(tmp_path_factory, plant_fmu, controller_fmu, controller_reference):
    """Factory: an .ssp archive from TOML text (default: SHORT_SOURCE) on the 0.3 s reference."""
    root = tmp_path_factory.mktemp("short")
    count = [0]

    def make(text=SHORT_SOURCE, name=None):
        count[0] += 1
        source = root / f"{name or 'short'}_{count[0]}.toml"
        source.write_text(text)
        return build_scenario(source, plant_fmu, controller_fmu, controller_reference, source.with_suffix(".ssp"))

    return make


def rewrite_member(archive, member, edit, out):
    """Copy `archive` to `out` with `member` replaced by edit(old bytes) (None: left out)."""
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == member:
                data = edit(data)
                if data is None:
                    continue
            dst.writestr(info, data)
    return out


def replace_text(old, new, count=1):
    """An edit for rewrite_member: replace `old` (which must be there) by `new` in a text member."""
    def edit(data):
        text = data.decode()
        assert old in text, old
        return text.replace(old, new, count).encode()

    return edit
