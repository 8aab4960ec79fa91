"""Which learning law a run may load: a shipped one, or a user's own whose module the user trusts.

A scenario, source or archive, is data that people download and share, and `law = "package.module:Class"`
in it would have the Python-backed controller import that module, whose top-level code runs on import
(`this`, `antigravity`, `venv.__main__` all do something then). So a law that is not shipped runs only
when its user names its module, or a package above it, as trusted: `--allow-law MODULE` on the command
line (repeatable), or ILC_FMI_TRUSTED_LAWS in the environment (comma-separated, for CI and notebooks).
The check reads the law's text only and runs in the tool before any FMU is loaded: nothing is imported
here (importlib.util.find_spec of a dotted name would import its parent packages).
"""

import os

from .initial_state import parameter_value
from .ssp import ScenarioError

ENVIRONMENT = "ILC_FMI_TRUSTED_LAWS"
SHIPPED = ("pd", "norm-optimal")


def _is_module_name(text):
    """Whether `text` is an absolute module name: identifiers joined by dots."""
    return all(part.isidentifier() for part in text.split("."))


def trusted_modules(allowed=()):
    """The modules the user trusts: `allowed` (--allow-law) and those ILC_FMI_TRUSTED_LAWS lists."""
    listed = [name.strip() for name in os.environ.get(ENVIRONMENT, "").split(",") if name.strip()]
    for name in listed:
        if not _is_module_name(name):
            raise ScenarioError(f"{ENVIRONMENT}: {name!r} is not a module name (package.module)")
    for name in allowed:
        if not _is_module_name(name):
            raise ScenarioError(f"--allow-law {name!r}: not a module name (package.module)")
    return tuple(allowed) + tuple(listed)


def law_module(law, where):
    """The module a user's law `package.module:Class` names, checked as text only."""
    module, colon, class_name = law.partition(":")
    if not colon or not _is_module_name(module) or not class_name.isidentifier():
        raise ScenarioError(f"{where}: law = {law!r}: expected one of {', '.join(map(repr, SHIPPED))} or "
                            "\"package.module:Class\" (an absolute module name)")
    return module


def check_law(law, where, allowed=()):
    """Raise ScenarioError (one line naming `where` and the law) unless `law` is shipped or its module trusted
    (`allowed` and the environment's)."""
    if law in SHIPPED:
        return
    module = law_module(law, where)
    if any(module == name or module.startswith(name + ".") for name in trusted_modules(allowed)):
        return
    raise ScenarioError(f"{where}: law = {law!r} is a user's law: running it imports {module}, which runs that "
                        f"module's code, and a scenario may come from anyone; if you trust it, opt in with "
                        f"--allow-law {module} or {ENVIRONMENT}={module}")


def check_scenario_law(scenario, allowed=(), where=None):
    """check_law for the law a loaded scenario's controller runs (its archive's, or what --set put over it)."""
    unit = scenario.units["controller"]
    if "law" in unit.variables:
        check_law(parameter_value(unit, "law"), where or scenario.archive, allowed)
