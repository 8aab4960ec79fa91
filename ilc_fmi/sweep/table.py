"""`points.csv`: one row per point, its values and how its trials went.

Columns: `point` (its folder), `status` (done, diverged, failed, pending), one column per axis,
`trials_run`, `stopped_trial` (the last trial that finished), `final_rms_deg` and `best_rms_deg`
(RMS over every joint and sample, of the last and of the best trial), `best_trial`, `seconds`,
`message` (why it failed or looks divergent), `within_floor_from_trial` and `drifting` (the run's
convergence criteria, `ilc_fmi.run.criteria`: from which trial on every trial is within 1.2 times
the floor trial's RMS, and whether the RMS from trial 20 on rises significantly; empty where the run
has no floor trial or too few trials), then per trial k and joint j `tK_max_deg_jJ` and
`tK_rms_deg_jJ`, and `tK_rms_deg` over all joints. Empty cells where a point has no such trial.
"""

import csv
import io


def rows(records, axes):
    """The table as a header and rows of text, from the points' records (in plan order); the number of joints
    is that of the trials recorded (one arm per sweep)."""
    count = max((len(r["trials"]) for r in records), default=0)
    n_joints = max((len(t["max_abs_error_deg"]) for r in records for t in r["trials"]), default=0)
    header = ["point", "status", *axes, "trials_run", "stopped_trial", "final_rms_deg", "best_rms_deg",
              "best_trial", "seconds", "message", "within_floor_from_trial", "drifting"]
    for k in range(count):
        header += [f"t{k}_max_deg_j{j}" for j in range(1, n_joints + 1)]
        header += [f"t{k}_rms_deg_j{j}" for j in range(1, n_joints + 1)]
        header.append(f"t{k}_rms_deg")
    table = []
    for record in records:
        trials = record["trials"]
        row = [record["point"], record["status"], *(_cell(record["values"][name]) for name in axes)]
        if trials:
            best = min(trials, key=lambda t: t["rms_all_deg"])
            row += [len(trials), trials[-1]["trial"], _cell(trials[-1]["rms_all_deg"]), _cell(best["rms_all_deg"]),
                    best["trial"]]
        else:
            row += [0, "", "", "", ""]
        row += [f"{record['seconds']:.2f}" if record.get("seconds") is not None else "", record.get("message", "")]
        convergence = record.get("convergence") or {}
        row += [_cell(convergence.get(name)) if convergence.get(name) is not None else ""
                for name in ("within_floor_from_trial", "drifting")]
        for k in range(count):
            if k < len(trials):
                row += [_cell(v) for v in trials[k]["max_abs_error_deg"]]
                row += [_cell(v) for v in trials[k]["rms_error_deg"]]
                row.append(_cell(trials[k]["rms_all_deg"]))
            else:
                row += [""] * (2 * n_joints + 1)
        table.append(row)
    return header, table


def _cell(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return value


def table_writer(records, axes):
    """write(binary file) for the table of `records`."""
    header, table = rows(records, axes)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(table)
    data = buffer.getvalue().encode()
    return lambda f: f.write(data)


def read_table(path):
    """points.csv as a list of {column: text}."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
