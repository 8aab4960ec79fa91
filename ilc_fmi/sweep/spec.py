"""The sweep file: a base scenario and the axes over its values (TOML), read and checked.

    scenario = "ellipse"             # a shipped name, or a .toml/.ssp path relative to this file
    trials = 3                       # optional: trials.count of every point
    [set]                            # optional: values every point runs with
    "controller.q_filter_cutoff" = 20.0
    [grid]                           # the cartesian product of these axes
    "controller.gamma" = [0.25, 0.5, 1.0]                          # a list
    "plant.payload_mass" = {start = 0.0, stop = 5.0, step = 2.5}   # a range, stop included
    "controller.Kd[1]" = {start = 10, stop = 1000, num = 3, log = true}   # num values, log spaced
    "scale(controller.Kp)" = [0.5, 1.0]    # a derived axis: Kp[i] = scale * the scenario's Kp[i]
    [zip]                            # axes that advance together (same length), one factor of the product
    "controller.Kp[2]" = [200, 250]
    "controller.Kd[2]" = [60, 80]
    [random]                         # `count` samples drawn with `seed`, for every cell of the product
    count = 20
    seed = 1
    "plant.seed" = {integers = [0, 2147483647]}    # also uniform = [a, b], log_uniform = [a, b], choice = [...]

Names are those `ilc-fmi show` lists and `--set` takes; each value is checked against the scenario
when the points are planned (see `plan`). Every error is one line naming the file and the key.
"""

import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

from ..files.toml_file import read_toml
from ..scenario.ssp import ScenarioError

MAX_SWEEP_BYTES = 1 << 20
MAX_POINTS = 100_000
MAX_FLOAT = sys.float_info.max  # a number in a sweep file must be a float: an integer beyond it is none
MAX_DRAWN_INTEGER = 2**63 - 1  # random integers are drawn as 64-bit integers
TOP_KEYS = {"scenario", "trials", "set", "grid", "zip", "random"}
RANDOM_KINDS = ("uniform", "log_uniform", "integers", "choice")
SCALE = re.compile(r"scale\(((?:plant|controller)\.[A-Za-z_][A-Za-z0-9_.]*)\)")


class SweepError(ScenarioError):
    """A sweep file that cannot be run; the message names the file and the key."""


@dataclass
class Axis:
    name: str  # a --set name, or scale(role.vector)
    kind: str  # grid, zip or random
    values: list = field(default_factory=list)  # grid and zip: the values; random: empty
    draw: tuple = ()  # random: (kind, arguments)

    @property
    def scale_of(self):
        """The vector a derived scale axis multiplies (`controller.Kp`), or None."""
        match = SCALE.fullmatch(self.name)
        return match.group(1) if match else None


@dataclass
class Sweep:
    path: Path
    scenario: str
    trials: int | None
    fixed: dict  # name -> value, for every point
    axes: list  # Axis, in the file's order within grid, zip, random
    random_count: int = 0
    random_seed: int = 0

    def axis_names(self):
        return [axis.name for axis in self.axes]

    def scenario_argument(self):
        """The scenario as the command line would name it: a path is relative to the sweep file."""
        given = Path(self.scenario)
        if given.suffix or len(given.parts) > 1:
            return str(given if given.is_absolute() else self.path.parent / given)
        return self.scenario


def load_sweep(path):
    path = Path(path)
    return parse_sweep(read_toml(path, MAX_SWEEP_BYTES, SweepError), path)


def parse_sweep(spec, path):
    def fail(key, problem):
        raise SweepError(f"{path}: {key}: {problem}")

    unknown = sorted(set(spec) - TOP_KEYS)
    if unknown:
        fail(unknown[0], f"unknown key; a sweep has {', '.join(sorted(TOP_KEYS))}")
    scenario = spec.get("scenario")
    if not isinstance(scenario, str) or not scenario.strip():
        fail("scenario", "needs a scenario: a shipped name or a path to a .toml/.ssp (scenario = \"ellipse\")")
    trials = spec.get("trials")
    if trials is not None and (not _is_int(trials) or trials < 1):
        fail("trials", f"{trials!r} is not a number of trials (an integer >= 1)")
    for section in ("set", "grid", "zip", "random"):
        if section in spec and not isinstance(spec[section], dict):
            fail(section, "must be a table ([" + section + "])")
    for section in ("grid", "zip"):
        if section in spec and not spec[section]:
            fail(section, "names no axis; give one or leave the table out")
    fixed = dict(spec.get("set", {}))
    for name, value in fixed.items():
        _check_name(f"set.{name!r}", name, fail)
        if not _is_scalar(value) and not (isinstance(value, list) and value and all(map(_is_scalar, value))):
            fail(f"set.{name!r}", f"{value!r} is not a value (a number, true/false, a string or a list of numbers)")
    axes = []
    for name, given in spec.get("grid", {}).items():
        axes.append(Axis(name, "grid", _values(f"grid.{name!r}", name, given, fail)))
    zipped = [Axis(name, "zip", _values(f"zip.{name!r}", name, given, fail))
              for name, given in spec.get("zip", {}).items()]
    if len({len(axis.values) for axis in zipped}) > 1:
        lengths = ", ".join(f"{axis.name} {len(axis.values)}" for axis in zipped)
        fail("zip", f"zipped axes need the same number of values ({lengths})")
    axes += zipped
    random = dict(spec.get("random", {}))
    count, seed = random.pop("count", None), random.pop("seed", None)
    if random or count is not None:
        if not _is_int(count) or count < 1:
            fail("random.count", f"{count!r} is not a number of samples (an integer >= 1)")
        if not _is_int(seed) or seed < 0:
            fail("random.seed", f"{seed!r} is not a seed (an integer >= 0); a random sample needs one")
        if not random:
            fail("random", "names no axis to draw")
        for name, given in random.items():
            axes.append(Axis(name, "random", draw=_draw(f"random.{name!r}", name, given, fail)))
    names = [axis.name for axis in axes]
    for name in names:
        if names.count(name) > 1 or name in fixed:
            fail(name, "is set twice (in two sections)")
    sweep = Sweep(path, scenario.strip(), trials, fixed, axes, count or 0, seed or 0)
    total = math.prod([len(a.values) for a in axes if a.kind == "grid"]) * (len(zipped[0].values) if zipped else 1) \
        * (count or 1)
    if total > MAX_POINTS:
        fail("grid", f"{total} points; at most {MAX_POINTS} in one sweep")
    return sweep


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value):
    """A finite number that a float holds (an integer of hundreds of digits is none)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and -MAX_FLOAT <= value <= MAX_FLOAT


def _is_scalar(value):
    return isinstance(value, (bool, str)) or _is_number(value)


def _check_name(key, name, fail):
    role = name.split(".", 1)[0]
    if SCALE.fullmatch(name):
        return
    if role not in ("plant", "controller", "trials") or "." not in name:
        fail(key, "names start with plant., controller. or trials. (see ilc-fmi show), "
             "or are a derived scale(controller.Kp)")


def _values(key, name, given, fail):
    """The values of a grid or zip axis: a list, or a range table."""
    _check_name(key, name, fail)
    if isinstance(given, list):
        values = given
    elif isinstance(given, dict):
        values = _range(key, given, fail)
    else:
        fail(key, f"{given!r} is not a list of values or a range table ({{start, stop, step}} or {{start, stop, num}})")
    if not values:
        fail(key, "empty axis: give at least one value")
    for value in values:
        if not _is_scalar(value):
            fail(key, f"{value!r} is not a value (a number, true/false or a string)")
    return list(values)


def _range(key, given, fail):
    unknown = sorted(set(given) - {"start", "stop", "step", "num", "log"})
    if unknown:
        fail(key, f"unknown range key {unknown[0]!r}; a range has start, stop and step, or start, stop, num and log")
    for part in ("start", "stop"):
        if not _is_number(given.get(part)):
            fail(key, f"range {part} {given.get(part)!r} is not a number")
    start, stop, log = given["start"], given["stop"], given.get("log", False)
    if not isinstance(log, bool):
        fail(key, f"range log = {log!r} is not true or false")
    if ("step" in given) == ("num" in given):
        fail(key, "a range needs either step or num")
    if not math.isfinite(float(stop) - float(start)):
        fail(key, f"range from {start!r} to {stop!r} spans more than a float holds")
    if "num" in given:
        num = given["num"]
        if not _is_int(num) or num < 1:
            fail(key, f"range num {num!r} is not a number of values (an integer >= 1)")
        if num > MAX_POINTS:
            fail(key, f"range has {num} values; at most {MAX_POINTS}")
        if log and (start <= 0 or stop <= 0):
            fail(key, "a log range needs start and stop > 0")
        if log and not math.isfinite(stop / start):
            fail(key, f"log range from {start!r} to {stop!r}: their ratio is more than a float holds")
        if num == 1:
            return [start]
        if log:
            ratio = math.log(stop / start) / (num - 1)
            return [_tidy(start * math.exp(i * ratio)) for i in range(num)]
        return [_tidy(start + i * (stop - start) / (num - 1)) for i in range(num)]
    step = given["step"]
    if log:
        fail(key, "a log range takes num, not step")
    if not _is_number(step):
        fail(key, f"range step {step!r} is not a number")
    if step == 0:
        fail(key, "range step is 0; it must move from start towards stop")
    steps = (stop - start) / step
    if steps < 0:
        fail(key, f"range step {step!r} goes away from stop {stop!r}")
    if not steps < MAX_POINTS:  # also an infinite number of steps, before any value is made
        fail(key, f"range has more than {MAX_POINTS} values")
    count = int(math.floor(steps * (1 + 1e-12) + 1e-9)) + 1
    if count > MAX_POINTS:
        fail(key, f"range has {count} values; at most {MAX_POINTS}")
    integers = all(_is_int(given[p]) for p in ("start", "step"))
    return [start + i * step if integers else _tidy(start + i * step) for i in range(count)]


def _tidy(value):
    """A computed value to 12 significant digits, so that 0.1 * 3 is 0.3 in the table and the run."""
    return float(f"{value:.12g}")


def _draw(key, name, given, fail):
    _check_name(key, name, fail)
    if not isinstance(given, dict) or len(given) != 1 or next(iter(given)) not in RANDOM_KINDS:
        fail(key, f"{given!r} is not a distribution: one of {', '.join(f'{{{k} = ...}}' for k in RANDOM_KINDS)}")
    kind, arguments = next(iter(given.items()))
    if not isinstance(arguments, list) or not arguments:
        fail(key, f"{kind} needs a list, has {arguments!r}")
    if kind == "choice":
        if not all(map(_is_scalar, arguments)):
            fail(key, f"choice {arguments!r} holds something that is not a value")
        return kind, list(arguments)
    if len(arguments) != 2 or not all(map(_is_number, arguments)) or arguments[0] > arguments[1]:
        fail(key, f"{kind} needs [low, high] with low <= high, has {arguments!r}")
    if not math.isfinite(float(arguments[1]) - float(arguments[0])):
        fail(key, f"{kind} from {arguments[0]!r} to {arguments[1]!r} spans more than a float holds")
    if kind == "integers" and not all(_is_int(a) and abs(a) <= MAX_DRAWN_INTEGER for a in arguments):
        fail(key, f"integers needs integer bounds within +-{MAX_DRAWN_INTEGER} (64 bits), has {arguments!r}")
    if kind == "log_uniform" and arguments[0] <= 0:
        fail(key, f"log_uniform needs bounds > 0, has {arguments!r}")
    return kind, list(arguments)
