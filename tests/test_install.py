"""A wheel install works like the checkout: built, installed in a fresh venv, it runs `ellipse` by name from an
empty folder, builds into the user's cache and writes nothing into site-packages."""

import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from ilc_fmi.files.toml_file import read_toml
from ilc_fmi.fmu import toolchain
from ilc_fmi.locations import CHECKOUT
from ilc_fmi.scenario.ssp import ScenarioError


def run(command, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, timeout=900, **kwargs)
    assert done.returncode == 0, f"{command}: {done.stdout[-1500:]}\n{done.stderr[-1500:]}"
    return done


def site_packages():
    """The folders this interpreter imports installed packages from, venv or not."""
    return [p for p in sys.path if Path(p).name in ("site-packages", "dist-packages") and Path(p).is_dir()]


@pytest.mark.skipif(CHECKOUT is None, reason="builds the wheel from a source checkout")
def test_a_wheel_installed_in_a_fresh_venv_runs_a_shipped_scenario_from_an_empty_folder(tmp_path):
    started = time.perf_counter()
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(CHECKOUT)])
    wheel = next((tmp_path / "dist").glob("ilc_fmi-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    package_files = {p.relative_to(CHECKOUT).as_posix() for p in (CHECKOUT / "ilc_fmi").rglob("*.py")}
    assert package_files <= names, sorted(package_files - names)
    shipped = {f"ilc_fmi/_data/{p.relative_to(CHECKOUT).as_posix()}" for folder in ("fmu_src", "regression")
               for p in (CHECKOUT / folder).rglob("*") if p.is_file()}
    shipped |= {f"ilc_fmi/_data/{folder}/{p.name}" for folder in ("scenarios", "sweeps")
                for p in (CHECKOUT / folder).glob("*.toml")}
    assert shipped <= names, sorted(shipped - names)
    metadata = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert 'Requires-Dist: tomli>=1.1; python_version < "3.11"' in metadata.splitlines()  # what 3.10 needs

    # A fresh venv; ilc-fmi from the wheel, the dependencies from this interpreter's site-packages (no download).
    # Not --system-site-packages: when this interpreter is itself a venv, that would give the base interpreter's.
    venv = tmp_path / "venv"
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    run([sys.executable, "-m", "venv", str(venv)])
    python = venv / "bin" / "python"
    venv_site = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                         env=clean).stdout.strip())
    (venv_site / "dependencies.pth").write_text("".join(f"{p}\n" for p in site_packages()))
    run([str(python), "-m", "pip", "install", "--no-deps", "-q", str(wheel)], env=clean)
    installed_at = time.perf_counter()
    site = Path(run([str(python), "-c", "import ilc_fmi, pathlib; print(pathlib.Path(ilc_fmi.__file__).parent)"],
                    cwd=tmp_path, env=clean).stdout.strip())
    assert site.is_relative_to(venv), site  # the wheel's copy, not this checkout
    before = sorted(p.relative_to(site).as_posix() for p in site.rglob("*"))

    empty = tmp_path / "empty"
    empty.mkdir()
    cache = tmp_path / "cache"
    # The user's cache is a fresh folder; zig's and the compiled libraries' caches stay shared with the suite,
    # so that the test does not rebuild the Windows C runtime.
    env = dict(clean, XDG_CACHE_HOME=str(cache), ILC_FMI_CACHE=str(toolchain.default_cache_dir()),
               ZIG_GLOBAL_CACHE_DIR=os.environ.get("ZIG_GLOBAL_CACHE_DIR") or str(
                   Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "zig"))
    env.pop("ILC_FMI_BUILD_DIR", None)
    done = run([str(venv / "bin" / "ilc-fmi"), "simulate", "ellipse", "--trials", "1"], cwd=empty, env=env)
    assert "trial 0: max |e|" in done.stdout and "Table III" in done.stdout
    assert (empty / "results" / "ellipse" / "summary.json").is_file()
    built = cache / "ilc-fmi" / "build"
    assert (built / "iiwa14.fmu").is_file() and (built / "scenarios" / "ellipse.ssp").is_file()
    done = run([str(venv / "bin" / "ilc-fmi"), "regress", "plant_cs_torques"], cwd=empty, env=env)
    assert "1 of 1 cases passed" in done.stdout  # the shipped case and its reference, from the wheel
    done = run([str(venv / "bin" / "ilc-fmi"), "sweeps"], cwd=empty, env=env)
    assert [line.split()[0] for line in done.stdout.splitlines()[1:]] == sorted(
        p.stem for p in (CHECKOUT / "sweeps").glob("*.toml"))
    found = run([str(python), "-c", "from ilc_fmi.scenario.catalog import find_sweep; print(find_sweep('gamma_kp'))"],
                cwd=empty, env=env).stdout.strip()
    assert Path(found).is_relative_to(site) and Path(found).is_file()  # the wheel's copy, by name
    assert sorted(p.relative_to(site).as_posix() for p in site.rglob("*") if "__pycache__" not in p.parts) == \
        [p for p in before if "__pycache__" not in p]
    assert sorted(p.name for p in empty.iterdir()) == ["results"]
    print(f"\nwheel {wheel.stat().st_size // 1024} KiB, {len(names)} files; built and installed in "
          f"{installed_at - started:.1f} s; first trial of ellipse from an empty folder "
          f"{time.perf_counter() - installed_at:.1f} s")


def test_an_installed_package_builds_into_the_users_cache_folder(tmp_path, monkeypatch):
    from ilc_fmi import locations

    monkeypatch.setattr(locations, "CHECKOUT", None)
    monkeypatch.delenv("ILC_FMI_BUILD_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    expected = tmp_path / "cache" / "ilc-fmi" / "build" if sys.platform.startswith("linux") else None
    assert expected is None or locations.default_build_dir() == expected
    assert locations.default_build_dir().parts[-2:] in (("ilc-fmi", "build"), ("Cache", "build"))
    monkeypatch.setenv("ILC_FMI_BUILD_DIR", str(tmp_path / "mine"))
    assert locations.default_build_dir() == tmp_path / "mine"


def oldest_python():
    """An interpreter of the oldest Python that requires-python admits, where a missing conditional dependency
    shows first: on PATH, else among pyenv's versions; None where the machine has none that runs."""
    if CHECKOUT is None:
        return None
    requires = read_toml(CHECKOUT / "pyproject.toml", 1 << 20, ScenarioError)["project"]["requires-python"]
    name = "python" + re.fullmatch(r">=\s*(3\.\d+)", requires).group(1)
    root = Path(os.environ.get("PYENV_ROOT") or Path.home() / ".pyenv")
    for candidate in [shutil.which(name), *sorted(root.glob(f"versions/{name[6:]}.*/bin/{name}"))]:
        if candidate and subprocess.run([str(candidate), "-c", ""], capture_output=True).returncode == 0:
            return str(candidate)
    return None


# the oldest supported Python by default (about 2.5 minutes); ILC_FMI_TEST_PYTHONS names others to try as well
OTHER_PYTHONS = os.environ.get("ILC_FMI_TEST_PYTHONS", "").split() or [p for p in [oldest_python()] if p]


@pytest.mark.skipif(CHECKOUT is None, reason="builds the wheel from a source checkout")
@pytest.mark.skipif(not OTHER_PYTHONS, reason="no interpreter of the oldest supported Python here (PATH or pyenv); "
                    "set ILC_FMI_TEST_PYTHONS to the interpreters to try")
@pytest.mark.parametrize("python", OTHER_PYTHONS or ["none"])
def test_the_wheel_installs_with_its_dependencies_and_runs_ellipse_under_another_python(python, tmp_path):
    """What a user of that Python does: a fresh venv, pip install the wheel (dependencies from the index,
    with their markers), one trial of ellipse from an empty folder."""
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(CHECKOUT)])
    wheel = next((tmp_path / "dist").glob("ilc_fmi-*.whl"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "ILC_FMI_BUILD_DIR")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    venv = tmp_path / "venv"
    run([python, "-m", "venv", str(venv)])
    run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(wheel)], env=env)
    empty = tmp_path / "empty"
    empty.mkdir()
    done = run([str(venv / "bin" / "ilc-fmi"), "simulate", "ellipse", "--trials", "1"], cwd=empty, env=env)
    assert "trial 0: max |e|" in done.stdout
    assert (empty / "results" / "ellipse" / "summary.json").is_file()
