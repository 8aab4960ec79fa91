"""Tables and plots of a run: convergence over trials, the paper's Table III side by side, figures."""

from dataclasses import dataclass

import numpy as np

# The paper's Table III: range (deg) and |e| avg (min, max) in degrees, Case I and Case II.
PAPER_TABLE_III = {
    "range_deg": [9.42, 27.39, 4.71, 37.45, 0.86, 10.08, 12.35],
    "case_1": [(0.13, 0.00, 0.29), (3.57, 1.45, 5.78), (0.11, 0.00, 0.21), (2.05, 0.00, 5.14),
               (0.12, 0.00, 0.25), (0.53, 0.00, 0.93), (0.14, 0.00, 0.30)],
    "case_2": [(0.14, 0.01, 0.26), (0.66, 0.00, 1.09), (0.11, 0.00, 0.22), (0.90, 0.00, 1.53),
               (0.11, 0.00, 0.25), (0.16, 0.00, 0.37), (0.15, 0.00, 0.31)],
    # the same in % of the range, as printed (not recomputed: the paper rounds before dividing)
    "case_1_pct": [(1.36, 0.00, 3.06), (13.02, 5.29, 21.09), (2.39, 0.00, 4.50), (5.47, 0.00, 13.73),
                   (13.45, 0.00, 28.78), (5.22, 0.00, 9.27), (1.17, 0.02, 2.40)],
    "case_2_pct": [(1.44, 0.05, 2.77), (2.39, 0.00, 3.99), (2.27, 0.03, 4.75), (2.39, 0.00, 4.09),
                   (12.18, 0.52, 28.82), (1.62, 0.00, 3.68), (1.24, 0.03, 2.51)],
}
CASE_II_TRIAL = 3


def number(value, width=0, decimals=3):
    """`value` with `decimals` decimals, or in scientific notation where that would show only zeros."""
    if value != 0 and abs(value) < 10 ** (1 - decimals):
        return f"{value:{width}.{max(decimals - 2, 1)}e}"
    return f"{value:{width}.{decimals}f}"


def _joint_count(summary):
    """The number of joints of a run: the length of its per-joint lists."""
    return len(summary["trials"][0]["max_abs_error_deg"]) if summary["trials"] else 0


def convergence_table(summary):
    lines = ["Convergence: max |e| per joint (deg), and RMS over all joints (deg)",
             "trial " + "".join(f"{'j' + str(i):>9}" for i in range(1, _joint_count(summary) + 1)) + f"{'RMS':>10}"]
    rows = [(str(entry["trial"]), entry) for entry in summary["trials"]]
    if summary.get("floor"):
        rows.append(("floor", summary["floor"]))
    for label, entry in rows:
        lines.append(f"{label:>5} " + "".join(number(v, 9) for v in entry["max_abs_error_deg"])
                     + number(entry["rms_all_deg"], 10, 4))
    if summary.get("floor"):
        lines.append("floor: trial 0 with the plant's own inverse dynamics as feedforward (no learning)")
    return "\n".join(lines)


def _triple(avg, low, high):
    return f"{avg:5.2f} ({low:4.2f}, {high:5.2f})"


def table_iii(summary):
    """Table III: |e| avg (min, max) per joint, in degrees and in % of the range; ours vs paper."""
    trials = summary["trials"]
    ranges = summary["range_deg"]
    cases = [("Case I", trials[0], "case_1")]
    if len(trials) > CASE_II_TRIAL:
        cases.append(("Case II", trials[CASE_II_TRIAL], "case_2"))
    out = [f"Table III: |e| avg (min, max); Case I = trial 0, Case II = trial {CASE_II_TRIAL}; ours | paper"]
    for unit in ("deg", "%"):
        header = f"{'joint':>5} {'range ours/paper':>17} "
        header += "".join(f"| {name + ' ' + unit + ' ours':<21} {'paper':<21}" for name, _, _ in cases)
        out.append(header)
        sums = np.zeros((len(cases), 2, 3))
        for j in range(len(PAPER_TABLE_III["range_deg"])):
            row = f"{j + 1:>5} {ranges[j]:8.2f}/{PAPER_TABLE_III['range_deg'][j]:<8.2f} "
            for c, (_, entry, paper) in enumerate(cases):
                ours = (entry["mean_abs_error_deg"][j], entry["min_abs_error_deg"][j], entry["max_abs_error_deg"][j])
                theirs = PAPER_TABLE_III[paper][j]
                if unit == "%":
                    ours = tuple(100 * v / ranges[j] for v in ours)
                    theirs = PAPER_TABLE_III[paper + "_pct"][j]
                sums[c, 0] += ours
                sums[c, 1] += theirs
                row += f"| {_triple(*ours):<21} {_triple(*theirs):<21}"
            out.append(row)
        row = f"{'avg':>5} {'':17} "
        for c in range(len(cases)):
            row += f"| {_triple(*sums[c, 0] / len(ranges)):<21} {_triple(*sums[c, 1] / len(ranges)):<21}"
        out.append(row)
    return "\n".join(out)


MAX_CURVES = 10  # learned-torque curves in one figure

PLOTS = ("tracking.png", "error.png", "convergence.png", "effort.png", "learning.png", "tool_error.png",
         "tool_path.png")


@dataclass
class RunCurves:
    """What the figures draw besides the summary: signals of the first and last trial, the learned torque
    of each trial and the tool point."""

    time: np.ndarray  # (N,) s
    q_d: np.ndarray  # (N, n) rad, n joints
    first: dict  # signals of the first trial, with "trial"
    last: dict  # signals of the last trial, with "trial"
    tau_ilc: dict  # trial -> (N, n) N.m, the torque it learned from the trial before (trials >= 1)
    tool_d: np.ndarray  # (N, 3) m, the desired tool point
    tool: dict  # trial -> (N, 3) m, for the first and the last trial


def _trials_shown(curves):
    """(signals, style, label) of the first trial and, if another, the last."""
    first, last = curves.first, curves.last
    shown = [(first, "b", f"trial {first['trial']}")]
    if last["trial"] != first["trial"]:
        shown.append((last, "r", f"trial {last['trial']}"))
    return shown


def plot_run(folder, summary, curves):
    """Write the figures PLOTS into `folder` (a RunFolder: each replaced atomically, no link followed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    name = summary["scenario"]
    paper = summary.get("settings", {}).get("paper_table_iii", False)
    trials = [e["trial"] for e in summary["trials"]]

    def trial_axis(ax):
        """A tick per trial while they fit, whole trials otherwise."""
        if len(trials) <= 20:
            ax.set_xticks(trials)
        else:
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))

    def save(fig, file):
        fig.tight_layout()
        folder.write(file, lambda f: fig.savefig(f, format="png", dpi=110))
        plt.close(fig)

    n_joints = _joint_count(summary)

    def joint_figure(file, title, curves_by_joint, ylabel):
        """One panel per joint in two columns and a panel for the legend, time on every panel's axis;
        `curves_by_joint` (values (N, n), style, label), the style a format string ("r--") or a colour."""
        rows = (n_joints + 2) // 2
        fig, axes = plt.subplots(rows, 2, figsize=(11, 11 * rows / 4), sharex=True, squeeze=False)
        for j, ax in enumerate(axes.flat[:n_joints]):
            for values, style, label in curves_by_joint:
                fmt, colour = (style, {}) if isinstance(style, str) else ("-", {"color": style})
                ax.plot(curves.time, values[:, j], fmt, lw=1.0, label=label, **colour)
            ax.set_ylabel(ylabel.format(j=j + 1))
            ax.grid(alpha=0.3)
        for ax in axes.flat[n_joints:]:
            ax.axis("off")
        for column in range(2):  # each column's lowest panel with a curve carries its time axis
            lowest = max((j for j in range(n_joints) if j % 2 == column), default=None)
            if lowest is not None:
                ax = axes.flat[lowest]
                ax.xaxis.set_tick_params(labelbottom=True)
                ax.set_xlabel("t (s)")
        handles, labels = axes.flat[0].get_legend_handles_labels()
        axes.flat[-1].legend(handles, labels, loc="center", fontsize=9)
        fig.suptitle(f"{name}: {title}")
        save(fig, file)

    shown = _trials_shown(curves)
    joint_figure("tracking.png", "joint tracking" + (" (as the paper's Fig. 3)" if paper else ""),
                 [(np.degrees(curves.q_d), "k-", "desired")]
                 + [(np.degrees(s["q"]), style + ("--" if style == "r" else ":"), label) for s, style, label in shown],
                 "q{j} (deg)")
    joint_figure("error.png", "tracking error e = q_d - q",
                 [(np.degrees(s["e"]), style + "-", label) for s, style, label in shown], "e{j} (deg)")

    learned = sorted(curves.tau_ilc)
    if len(learned) > MAX_CURVES:  # a readable figure: evenly spread trials, the first and the last among them
        learned = [learned[i] for i in np.unique(np.linspace(0, len(learned) - 1, MAX_CURVES).round().astype(int))]
    colours = plt.cm.viridis(np.linspace(0.1, 0.9, max(len(learned), 1)))
    joint_figure("learning.png", "learned feedforward torque tau_ilc, per trial",
                 [(curves.tau_ilc[k], colours[i], f"trial {k}") for i, k in enumerate(learned)], "tau_ilc{j} (N.m)")

    # convergence: per joint, and over all joints beside the floor computed the same way
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    max_err = np.array([e["max_abs_error_deg"] for e in summary["trials"]])
    rms_err = np.array([e["rms_error_deg"] for e in summary["trials"]])
    overall = [("max |e|", max_err, max_err.max(axis=1), "worst joint", "max_abs_error_deg", max),
               ("RMS e", rms_err, np.sqrt(np.mean(rms_err**2, axis=1)), "all joints", "rms_error_deg",
                lambda v: float(np.sqrt(np.mean(np.square(v)))))]
    for ax, (title, per_joint, combined, which, key, combine) in zip(axes, overall):
        for j in range(n_joints):
            ax.semilogy(trials, per_joint[:, j], "o-", lw=1.0, ms=4, label=f"joint {j + 1}")
        ax.semilogy(trials, combined, "ks-", lw=2.2, ms=5, label=which)
        if summary.get("floor"):
            floor = combine(summary["floor"][key])
            ax.axhline(floor, color="k", ls=":", label=f"floor, {which}: {number(floor, 0, 3)}")
        ax.set_xlabel("trial")
        ax.set_ylabel(f"{title} (deg)")
        trial_axis(ax)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"{name}: error versus trial (floor: trial 0 with the plant's own inverse dynamics)")
    save(fig, "convergence.png")

    # effort: learning should move torque from feedback to feedforward
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for ax, key, title, log in ((axes[0], "rms_tau_fb_Nm", "RMS feedback torque tau_fb", True),
                                (axes[1], "rms_tau_ilc_Nm", "RMS learned torque tau_ilc", False)):
        values = np.array([e[key] for e in summary["trials"]])
        for j in range(n_joints):
            (ax.semilogy if log else ax.plot)(trials, values[:, j], "o-", lw=1.0, ms=4, label=f"joint {j + 1}")
        ax.set_xlabel("trial")
        ax.set_ylabel(f"{title} (N.m)")
        trial_axis(ax)
        ax.grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{name}: where the torque comes from, per trial")
    save(fig, "effort.png")

    # the tool point: error in mm over time, and per trial
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    for s, style, label in shown:
        error_mm = 1000 * np.linalg.norm(curves.tool[s["trial"]] - curves.tool_d, axis=1)
        axes[0].plot(curves.time, error_mm, style + "-", lw=1.0, label=label)
    axes[0].set_xlabel("t (s)")
    axes[0].set_ylabel("|tool point error| (mm)")
    axes[0].legend(fontsize=8)
    for key, style, label in (("max_tool_error_mm", "o-", "max"), ("rms_tool_error_mm", "s--", "RMS")):
        axes[1].semilogy(trials, [e[key] for e in summary["trials"]], "k" + style, label=label)
    axes[1].set_xlabel("trial")
    axes[1].set_ylabel("tool point error (mm)")
    trial_axis(axes[1])
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"{name}: tool point error (distance from the desired point)")
    save(fig, "tool_error.png")

    # the tool point's path in all three planes of the base frame (the error of a joint-space law is rarely in one
    # plane), and the error along each axis over time
    fig, axes = plt.subplots(2, 2, figsize=(11, 10))
    for ax, (i, k) in zip(axes.flat, ((0, 1), (0, 2), (1, 2))):
        ax.plot(curves.tool_d[:, i] * 1000, curves.tool_d[:, k] * 1000, "k-", lw=1.0, label="desired")
        for s, style, label in shown:
            path = curves.tool[s["trial"]]
            ax.plot(path[:, i] * 1000, path[:, k] * 1000, style + ("--" if style == "r" else ":"), lw=1.0,
                    label=label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"{'xyz'[i]} (mm)")
        ax.set_ylabel(f"{'xyz'[k]} (mm)")
        ax.set_title(f"{'XYZ'[i]}{'XYZ'[k]} plane", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    along = axes[1, 1]
    for s, style, label in shown:
        error_mm = 1000 * (curves.tool[s["trial"]] - curves.tool_d)
        for axis, dash in zip(range(3), ("-", "--", ":")):
            along.plot(curves.time, error_mm[:, axis], dash, color=style, lw=1.0, label=f"{label}, {'xyz'[axis]}")
    along.set_xlabel("t (s)")
    along.set_ylabel("tool point error (mm)")
    along.set_title("error along each axis: tool - desired", fontsize=10)
    along.grid(alpha=0.3)
    along.legend(fontsize=7, ncol=2)
    fig.suptitle(f"{name}: tool point path in the base frame")
    save(fig, "tool_path.png")
