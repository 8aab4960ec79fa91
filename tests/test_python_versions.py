"""Every Python that `requires-python` admits gets what it needs: on 3.10 the standard library has no
tomllib, so the package declares tomli there and reads its TOML files with it."""

import subprocess
import sys
import textwrap

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet

from ilc_fmi.files.toml_file import read_toml
from ilc_fmi.locations import CHECKOUT
from ilc_fmi.scenario.ssp import ScenarioError

needs_checkout = pytest.mark.skipif(CHECKOUT is None, reason="reads the checkout's pyproject.toml")


def project():
    return read_toml(CHECKOUT / "pyproject.toml", 1 << 20, ScenarioError)["project"]


@needs_checkout
def test_tomli_is_a_dependency_exactly_where_tomllib_is_missing():
    requirements = [Requirement(text) for text in project()["dependencies"]]
    tomli = [r for r in requirements if r.name == "tomli"]
    assert len(tomli) == 1, project()["dependencies"]
    for minor, needed in ((10, True), (11, False), (12, False), (13, False)):
        assert tomli[0].marker.evaluate({"python_version": f"3.{minor}"}) is needed, minor


@needs_checkout
def test_requires_python_and_the_classifiers_say_3_10_to_3_13_and_ruff_checks_against_3_10():
    assert SpecifierSet(project()["requires-python"]).contains("3.10")
    python = "Programming Language :: Python :: 3."
    listed = [c.rsplit(" :: ", 1)[1] for c in project()["classifiers"] if c.startswith(python)]
    assert listed == ["3.10", "3.11", "3.12", "3.13"]
    assert all(SpecifierSet(project()["requires-python"]).contains(v) for v in listed)
    assert read_toml(CHECKOUT / "pyproject.toml", 1 << 20, ScenarioError)["tool"]["ruff"]["target-version"] == "py310"


def test_the_toml_readers_fall_back_to_tomli_when_tomllib_is_missing(tmp_path):
    """As on 3.10: tomllib cannot be imported. tomli is the same parser, published on PyPI; where it is not
    installed, the standard library's module stands in for it under its name."""
    (tmp_path / "bad.toml").write_text("name = \n")
    script = textwrap.dedent(f"""
        import sys
        try:
            import tomli
        except ImportError:
            import tomllib as tomli
            sys.modules["tomli"] = tomli
        sys.modules["tomllib"] = None
        from ilc_fmi.files import toml_file
        from ilc_fmi.scenario import scenario_source
        from ilc_fmi.locations import SCENARIO_DIR
        assert toml_file.tomllib is tomli
        print(scenario_source.read_source(SCENARIO_DIR / "ellipse.toml")["name"])
        try:
            toml_file.read_toml({str(tmp_path / "bad.toml")!r}, 1000, scenario_source.ScenarioError)
        except scenario_source.ScenarioError as err:
            print(err)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-1500:]
    name, error = done.stdout.splitlines()
    assert name == "ellipse"
    assert error.startswith(f"{tmp_path / 'bad.toml'}: not valid TOML: ")
