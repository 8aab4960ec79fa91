"""What a resumed run reads back from its folder, checked against a schema before it is used.

`summary.json` (a run's trials, read by `simulate --resume` and by a sweep for each point) and
`sweep.json` (a sweep's points, read by `sweep --resume`) are files on disk, edited or damaged as
any other input may be. A schema here is plain data:

    str, bool        a value of that type
    INDEX            an integer >= 0 (never true/false)
    REAL             an int or a float, never true/false (non-finite allowed: a diverging trial's
                     statistics can be inf, and json writes them as Infinity)
    JOINTS           a list of REALs, one per joint (1 to MAX_JOINTS; a summary's lists all of one length)
    [schema]         a list whose items fit schema
    {"key": schema}  a table holding each key (a key ending in "?" may be missing); other keys are
                     left alone, unread
    Each(schema)     a table of any string keys whose values fit schema
    Either(a, b)     fits a or b
    ANY              anything json holds

`problem(value, schema)` says in one line what does not fit, naming the place (`trials[2].rms_all_deg`).
"""

from dataclasses import dataclass

from ..arm.description import MAX_JOINTS


@dataclass(frozen=True)
class Each:
    values: object


@dataclass(frozen=True)
class Either:
    first: object
    second: object


INDEX, REAL, JOINTS, ANY = "index", "real", "joints", "any"

TRIAL = {
    "trial": INDEX,
    "max_abs_error_deg": JOINTS, "mean_abs_error_deg": JOINTS, "min_abs_error_deg": JOINTS, "rms_error_deg": JOINTS,
    "rms_all_deg": REAL,
    "rms_tau_fb_Nm?": JOINTS, "rms_tau_ilc_Nm?": JOINTS, "max_abs_tau_ilc_Nm?": JOINTS,
    "max_tool_error_mm?": REAL, "rms_tool_error_mm?": REAL,
}
SUMMARY = {
    "digest": str,
    "trials": [TRIAL],
    "compact?": bool,
    "settings?": Each(ANY),
    "parameters?": Each(Each(ANY)),
    "archive_members?": Each(str),
    "stopped?": str,
    "diverging?": str,
}
SWEEP_TRIAL = {key: TRIAL[key] for key in ("trial", "max_abs_error_deg", "rms_error_deg", "rms_all_deg")}
OPTIONAL_REAL = Either(REAL, None)
SWEEP_POINT = {
    "point": str,
    "digest": str,
    "status": str,
    "message": str,
    "trials": [SWEEP_TRIAL],
    "seconds?": OPTIONAL_REAL,
    "cpu_seconds?": OPTIONAL_REAL,
    "worker?": Either(INDEX, None),
    "max_rss_kib?": Either(INDEX, None),
}
SWEEP_STATE = {"points": [SWEEP_POINT]}


def problem(value, schema, where=""):
    """What in `value` does not fit `schema`, as one line naming the place; None when it fits."""
    if schema is ANY:
        return None
    if schema is None:
        return None if value is None else _wrong(where, value, "null")
    if isinstance(schema, Either):
        if problem(value, schema.first, where) is None or problem(value, schema.second, where) is None:
            return None
        return problem(value, schema.first, where)
    if schema in (str, bool):
        return None if isinstance(value, schema) else _wrong(where, value, "a string" if schema is str else
                                                            "true or false")
    if schema in (INDEX, REAL):
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if schema is REAL:
            return None if number else _wrong(where, value, "a number")
        return None if number and isinstance(value, int) and value >= 0 else _wrong(where, value,
                                                                                   "an integer >= 0")
    if schema is JOINTS:
        if not (isinstance(value, list) and 1 <= len(value) <= MAX_JOINTS):
            return _wrong(where, value, f"a list of 1 to {MAX_JOINTS} numbers, one per joint")
        return next(filter(None, (problem(v, REAL, f"{where}[{i}]") for i, v in enumerate(value))), None)
    if isinstance(schema, list):
        if not isinstance(value, list):
            return _wrong(where, value, "a list")
        return next(filter(None, (problem(v, schema[0], f"{where}[{i}]") for i, v in enumerate(value))), None)
    if isinstance(schema, Each):
        if not isinstance(value, dict):
            return _wrong(where, value, "a table")
        return next(filter(None, (problem(v, schema.values, _key(where, k)) for k, v in value.items())), None)
    if not isinstance(value, dict):
        return _wrong(where, value, "a table")
    for key, part in schema.items():
        name = key.removesuffix("?")
        if name not in value:
            if key.endswith("?"):
                continue
            return f"{_key(where, name)}: missing"
        found = problem(value[name], part, _key(where, name))
        if found:
            return found
    return None


def _key(where, name):
    return f"{where}.{name}" if where else name


def _wrong(where, value, needed):
    shown = repr(value)
    shown = shown if len(shown) <= 40 else shown[:37] + "..."
    return f"{where or 'the file'}: is {shown}, needs {needed}"


STATUSES = ("pending", "done", "diverged", "failed")


def summary_problem(summary):
    """What is wrong with a summary.json read back (its schema, and trials numbered 0, 1, 2, ...); or None."""
    found = problem(summary, SUMMARY)
    if found:
        return found
    joints = None
    for position, entry in enumerate(summary["trials"]):
        if entry["trial"] != position:
            return f"trials[{position}].trial: is {entry['trial']}, needs {position} (trials in order from 0)"
        joints = joints or len(entry["max_abs_error_deg"])
        per_joint = [entry[key.rstrip("?")] for key, schema in TRIAL.items() if schema is JOINTS
                     and key.rstrip("?") in entry]
        if any(len(v) != joints for v in per_joint):
            return f"trials[{position}]: per-joint lists of another length than trial 0's {joints}"
    return None


def sweep_state_problem(state):
    """What is wrong with a sweep.json read back (its schema, statuses, finished points with trials); or None."""
    found = problem(state, SWEEP_STATE)
    if found:
        return found
    for position, record in enumerate(state["points"]):
        where = f"points[{position}]"
        if record["status"] not in STATUSES:
            return f"{where}.status: is {record['status']!r}, needs one of {', '.join(STATUSES)}"
        if record["status"] in ("done", "diverged") and not record["trials"]:
            return f"{where}: is {record['status']} with no trials"
    return None
