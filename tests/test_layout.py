"""The package's folders read in the order the data flows, and every import points down that order.

arm -> task -> laws -> fmu -> scenario -> run -> analysis -> the commands that use them all. A module may
import from its own folder and from folders below its own, never from one above: the layers stay
readable from the bottom up, and a lower one can be used (and bundled, as the controller FMU bundles
laws/, task/reference_file.py and files/regular.py) without what sits above it.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "ilc_fmi"
LAYERS = [
    {"files", "text", "locations"},  # reading and writing files, printing, where the package's data are
    {"arm"},  # an arm file -> its kinematics and dynamics
    {"task"},  # the reference a trial tracks
    {"laws"},  # the learning laws, plain numpy
    {"fmu"},  # the plant and controller FMUs built
    {"scenario"},  # SSP archives of the two FMUs, their settings
    {"run", "build"},  # trials and their results; building what scenarios need
    {"analysis"},  # the trial-to-trial map before and after trials
    {"new_scenario", "sweep", "regress"},  # commands that use all of the above
    {"cli", "pytest_plugin", "__init__"},  # the package's faces
]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def _imports(path):
    """(top-level folder or module of ilc_fmi imported, line) for every import of ilc_fmi in `path`."""
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    package = parts[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            target = package[: len(package) - node.level + 1] + (node.module.split(".") if node.module else [])
        elif node.module and node.module.split(".")[0] == "ilc_fmi":
            target = node.module.split(".")[1:]
        else:
            continue
        for alias in node.names:
            yield (target or [alias.name])[0], node.lineno


def _modules():
    return [p for p in PACKAGE.rglob("*.py") if "_data" not in p.relative_to(PACKAGE).parts]


def test_every_folder_and_loose_module_has_a_layer():
    tops = {p.relative_to(PACKAGE).with_suffix("").parts[0] for p in _modules()}
    assert tops <= set(RANK), f"place these in LAYERS: {sorted(tops - set(RANK))}"


def test_the_top_level_holds_at_most_eight_loose_modules():
    loose = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(loose) <= 8, loose


def test_no_import_points_up_the_data_flow():
    upward = []
    for path in _modules():
        own = path.relative_to(PACKAGE).with_suffix("").parts[0]
        for imported, line in _imports(path):
            if imported != own and RANK.get(imported, -1) > RANK[own]:
                upward.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {imported}")
    assert not upward, upward
