"""The regression report: a few lines per case, and a plot of the worst failing signals in their tubes."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the non-interactive backend)

from ..files.owned_folder import OwnedFolder  # noqa: E402
from .cases import CASE_NAME  # noqa: E402

PLOTTED = 4  # worst failing signals per plot
PLOT_NAME = CASE_NAME + r"\.png"  # <case>.png


class ReportFolder(OwnedFolder):
    """The folder the failing cases' plots go into, taken as `simulate` takes its results folder: locked, held
    open, no link followed, a user's own file of a plot's name refused rather than replaced, each plot written
    atomically and listed in the manifest. Without `keep_previous` the plots of the run before are removed
    first, so that the folder shows this run's failures only."""

    def __init__(self, path, keep_previous=False):
        super().__init__(path, (PLOT_NAME,))
        self.keep_previous = keep_previous

    def __enter__(self):
        super().__enter__()
        try:
            self.start(self.keep_previous, kind="regress report")
        except BaseException:
            self.__exit__()
            raise
        return self

    def plot(self, outcome):
        """Plot `outcome`'s worst signals into <case>.png here; set and return outcome.plot (None: nothing to draw)."""
        outcome.plot = plot(outcome, self)
        return outcome.plot


def text(outcome):
    """PASS/FAIL line of a case, then one indented line per finding."""
    case = outcome.case
    if outcome.passed:
        worst = outcome.comparison.worst
        closest = f"; closest: {worst[0]} at {100 * worst[1]:.2g} % of its tolerance" if worst else ""
        return f"PASS {case.name}: {outcome.compared} signals within the tolerance{closest}"
    lines = [f"FAIL {case.name} ({case.path})"]
    lines += [f"  {finding.message}" for finding in outcome.findings]
    if outcome.plot:
        lines.append(f"  plot: {outcome.plot}")
    return "\n".join(lines)


# The units of the FMUs' outputs, by name stem (q[3] -> q).
UNITS = {"q": "rad", "qd": "rad/s", "e": "rad", "tau": "N.m", "tau_id": "N.m", "tau_fb": "N.m", "tau_ilc": "N.m"}


def plot(outcome, folder):
    """Deviation from the reference and tube of the worst failing signals, as <case>.png in `folder` (a
    ReportFolder); return its path, or None if no signal has a tube."""
    worst = sorted((f for f in outcome.findings if f.band is not None), key=lambda f: -f.severity)[:PLOTTED]
    if not worst:
        return None
    figure, axes = plt.subplots(len(worst), 1, figsize=(9, 2.6 * len(worst)), squeeze=False, sharex=True)
    for ax, finding in zip(axes[:, 0], worst):
        time, reference, result, low, high = finding.band
        # Deviations, not values: a tube of 1e-9 around a swing of 1 rad is invisible otherwise.
        ax.fill_between(time, low - reference, high - reference, color="tab:green", alpha=0.3, label="tolerance")
        ax.plot(time, result - reference, "r-", lw=1, label="result - reference")
        ax.axhline(0.0, color="k", lw=0.5)
        if finding.time is not None:
            ax.axvline(finding.time, color="tab:red", lw=0.8, alpha=0.6)
        unit = UNITS.get(finding.signal.split("[")[0])
        ax.set_ylabel(f"{finding.signal} - ref" + (f" ({unit})" if unit else ""))
        ax.set_title(finding.message.split(";")[0], fontsize=8, loc="left")
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("time (s)")
    figure.suptitle(f"{outcome.case.name}: worst signals", fontsize=10)
    figure.tight_layout()
    name = f"{outcome.case.name}.png"
    folder.write(name, lambda f: figure.savefig(f, format="png", dpi=90))
    plt.close(figure)
    return folder.path / name
