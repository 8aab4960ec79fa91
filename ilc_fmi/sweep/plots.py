"""The sweep's figures: final RMS against each axis (and a heatmap for two), and convergence curves.

    final_rms.png     the last trial's RMS error against each axis, one panel per axis; with random
                      samples, the median over the samples of each value and their 10-90 % band
    heatmap.png       for exactly two grid or zipped axes with more than one value: the final RMS
                      of every cell (median over the random samples, if any; failed cells say so)
    convergence.png   RMS error against trial for every point; with random samples, the median and
                      the 10-90 % band of each cell
"""

from collections import defaultdict

import numpy as np

PLOTS = ("final_rms.png", "heatmap.png", "convergence.png")


def _numeric(values):
    """Positions for the axis' values: the numbers themselves, else their order of first appearance."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return [float(v) for v in values], None
    labels = list(dict.fromkeys(str(v) for v in values))
    return [float(labels.index(str(v))) for v in values], labels


def _save(out, figure, name):
    """Into the sweep's folder (an OwnedFolder), atomically and never through a link."""
    out.write(name, lambda f: figure.savefig(f, format="png", dpi=110))


def plot_sweep(out, records, sweep):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    ran = [r for r in records if r["trials"]]
    axes = sweep.axis_names()
    cell_axes = [a.name for a in sweep.axes if a.kind != "random"]
    sampled = bool(sweep.random_count)
    final = np.array([r["trials"][-1]["rms_all_deg"] for r in ran])

    figure, panels = plt.subplots(1, max(len(axes), 1), figsize=(4.2 * max(len(axes), 1), 3.6), squeeze=False)
    for panel, name in zip(panels[0], axes):
        x, labels = _numeric([r["values"][name] for r in ran])
        panel.scatter(x, final, s=14, alpha=0.6 if sampled else 1.0, color="C0")
        if sampled and name in cell_axes:
            groups = defaultdict(list)
            for xi, f in zip(x, final):
                groups[xi].append(f)
            xs = sorted(groups)
            panel.plot(xs, [np.median(groups[v]) for v in xs], color="C1", label="median")
            panel.fill_between(xs, [np.percentile(groups[v], 10) for v in xs],
                               [np.percentile(groups[v], 90) for v in xs], color="C1", alpha=0.2, label="10-90 %")
            panel.legend(fontsize=7)
        if labels:
            panel.set_xticks(range(len(labels)), labels)
        panel.set_yscale("log")
        panel.set_xlabel(name)
        panel.set_ylabel("final RMS error (deg)")
        panel.grid(True, alpha=0.3)
    figure.tight_layout()
    _save(out, figure, "final_rms.png")
    plt.close(figure)

    varying = [name for name in cell_axes if len({repr(r["values"][name]) for r in records}) > 1]
    if len(varying) == 2:
        _heatmap(plt, out, records, varying)

    figure, panel = plt.subplots(figsize=(6.4, 4.2))
    cells = defaultdict(list)
    for r in ran:
        cells[tuple(r["cell"])].append([t["rms_all_deg"] for t in r["trials"]])
    for n, (cell, curves) in enumerate(cells.items()):
        color = f"C{n % 10}"
        label = ", ".join(f"{a}={v:g}" if isinstance(v, float) else f"{a}={v}" for a, v in zip(cell_axes, cell))
        for i, curve in enumerate(curves):
            panel.plot(range(len(curve)), curve, color=color, alpha=0.35 if sampled else 0.9,
                       lw=0.8 if sampled else 1.2, label=None if sampled or i else label or None)
        if sampled:
            length = min(len(c) for c in curves)
            stack = np.array([c[:length] for c in curves])
            trials = range(length)
            panel.plot(trials, np.median(stack, axis=0), color=color, lw=2.2, label=(label + " median").strip())
            panel.fill_between(trials, np.percentile(stack, 10, axis=0), np.percentile(stack, 90, axis=0),
                               color=color, alpha=0.18)
    panel.set_yscale("log")
    panel.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    panel.set_xlabel("trial")
    panel.set_ylabel("RMS error over all joints (deg)")
    panel.set_title(f"{sweep.path.stem}: {len(ran)} points" + (", median and 10-90 % band" if sampled else ""))
    panel.grid(True, which="both", alpha=0.3)
    if len(cells) <= 12:
        panel.legend(fontsize=7)
    figure.tight_layout()
    _save(out, figure, "convergence.png")
    plt.close(figure)


def _heatmap(plt, out, records, cell_axes):
    """Final RMS per cell, median over its random samples; a cell whose points all failed says so."""
    first = list(dict.fromkeys(r["values"][cell_axes[0]] for r in records))
    second = list(dict.fromkeys(r["values"][cell_axes[1]] for r in records))
    grid = np.full((len(second), len(first)), np.nan)
    groups = defaultdict(list)
    for r in records:
        cell = (first.index(r["values"][cell_axes[0]]), second.index(r["values"][cell_axes[1]]))
        groups[cell].extend([r["trials"][-1]["rms_all_deg"]] if r["trials"] and r["status"] != "failed" else [])
    for (i, j), values in groups.items():
        if values:
            grid[j, i] = np.median(values)
    figure, panel = plt.subplots(figsize=(1.2 * len(first) + 3, 0.8 * len(second) + 2.2))
    image = panel.imshow(np.log10(grid), origin="lower", aspect="auto", cmap="viridis_r")
    for (i, j), values in groups.items():
        panel.text(i, j, f"{grid[j, i]:.3g}" if values else "failed", ha="center", va="center", fontsize=8,
                   color="w" if values else "k")
    panel.set_xticks(range(len(first)), [f"{v:g}" if isinstance(v, float) else str(v) for v in first])
    panel.set_yticks(range(len(second)), [f"{v:g}" if isinstance(v, float) else str(v) for v in second])
    panel.set_xlabel(cell_axes[0])
    panel.set_ylabel(cell_axes[1])
    figure.colorbar(image, label="log10 final RMS error (deg)")
    panel.set_title("final RMS error (deg)")
    figure.tight_layout()
    _save(out, figure, "heatmap.png")
    plt.close(figure)
