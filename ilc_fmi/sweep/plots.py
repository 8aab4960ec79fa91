"""The sweep's figures: final RMS against each axis (and a heatmap for two), and convergence curves.

    final_rms.png     the last trial's RMS error against each axis, one panel per axis, coloured by
                      another axis; with random samples, the median over the samples of each value and
                      their 10-90 % band
    heatmap.png       for exactly two grid or zipped axes with more than one value: the final RMS
                      of every cell (median over the random samples, if any; failed cells say so)
    convergence.png   RMS error against trial for every point, a sequential colour per cell, diverged
                      cells dashed, the legend outside; with random samples, the median and the
                      10-90 % band of each cell
"""

from collections import defaultdict

import numpy as np

PLOTS = ("final_rms.png", "heatmap.png", "convergence.png")
LEGEND_MAX = 40  # cells named in convergence.png's legend; beyond that the colours alone tell the order


def _by_other_axis(plt, figure, panel, x, final, other_values, other, sampled):
    """Final RMS against this axis, coloured by another one: a line per value of it (a grid), or a colour
    scale (many values, as random draws)."""
    positions, labels = _numeric(other_values)
    distinct = sorted(set(positions))
    cmap = plt.get_cmap("viridis")
    if len(distinct) > 12:
        points = panel.scatter(x, final, s=14, c=positions, cmap=cmap, alpha=0.7 if sampled else 1.0)
        figure.colorbar(points, ax=panel, label=other)
        return
    for n, value in enumerate(distinct):
        chosen = [i for i, p in enumerate(positions) if p == value]
        order = sorted(chosen, key=lambda i: x[i])
        name = labels[int(value)] if labels else f"{value:g}"
        panel.plot([x[i] for i in order], [final[i] for i in order], "o-" if not sampled else "o", ms=4,
                   color=cmap(0.9 * n / max(len(distinct) - 1, 1)), alpha=0.6 if sampled else 1.0,
                   lw=1.2, label=f"{other}={name}")
    panel.legend(fontsize=7, loc="best")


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

    figure, panels = plt.subplots(1, max(len(axes), 1), figsize=(4.6 * max(len(axes), 1), 3.8), squeeze=False)
    for panel, name in zip(panels[0], axes):
        x, labels = _numeric([r["values"][name] for r in ran])
        # coloured by another grid or zipped axis (a random draw's value means nothing to colour by)
        other = next((a for a in cell_axes if a != name and len({repr(r["values"][a]) for r in ran}) > 1), None)
        if other is None:
            panel.scatter(x, final, s=14, alpha=0.6 if sampled else 1.0, color="C0")
        else:
            _by_other_axis(plt, figure, panel, x, final, [r["values"][other] for r in ran], other, sampled)
        if sampled and name in cell_axes:
            groups = defaultdict(list)
            for xi, f in zip(x, final):
                groups[xi].append(f)
            xs = sorted(groups)
            panel.plot(xs, [np.median(groups[v]) for v in xs], color="k", label="median")
            panel.fill_between(xs, [np.percentile(groups[v], 10) for v in xs],
                               [np.percentile(groups[v], 90) for v in xs], color="k", alpha=0.12, label="10-90 %")
            panel.legend(fontsize=7, loc="lower right")
        if labels:
            panel.set_xticks(range(len(labels)), labels)
        _log_axis(matplotlib, panel)
        panel.set_xlabel(name)
        panel.set_ylabel("final RMS error (deg)")
        panel.grid(True, alpha=0.3)
    figure.tight_layout()
    _save(out, figure, "final_rms.png")
    plt.close(figure)

    varying = [name for name in cell_axes if len({repr(r["values"][name]) for r in records}) > 1]
    if len(varying) == 2:
        _heatmap(plt, out, records, varying)

    figure, panel = plt.subplots(figsize=(8.4, 4.4))
    cells, diverged = defaultdict(list), set()
    for r in ran:
        cells[tuple(r["cell"])].append([t["rms_all_deg"] for t in r["trials"]])
        if r["status"] == "diverged":
            diverged.add(tuple(r["cell"]))
    # One colour per cell along a sequential map in plan order (neighbouring values get neighbouring colours,
    # however many cells); a cell with a diverged point is dashed and says so in the legend.
    colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, max(len(cells), 2)))
    for n, (cell, curves) in enumerate(cells.items()):
        color = colors[n]
        label = ", ".join(f"{a}={v:g}" if isinstance(v, float) else f"{a}={v}" for a, v in zip(cell_axes, cell))
        label += " (diverged)" if cell in diverged else ""
        style = "--" if cell in diverged else "-"
        for i, curve in enumerate(curves):
            panel.plot(range(len(curve)), curve, style, color=color, alpha=0.35 if sampled else 0.9,
                       lw=0.8 if sampled else 1.4, label=None if sampled or i else label or None)
        if sampled:
            length = min(len(c) for c in curves)
            stack = np.array([c[:length] for c in curves])
            trials = range(length)
            panel.plot(trials, np.median(stack, axis=0), color=color, lw=2.2, label=(label + " median").strip())
            panel.fill_between(trials, np.percentile(stack, 10, axis=0), np.percentile(stack, 90, axis=0),
                               color=color, alpha=0.18)
    _log_axis(matplotlib, panel)
    panel.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    panel.set_xlabel("trial")
    panel.set_ylabel("RMS error over all joints (deg)")
    panel.set_title(f"{sweep.path.stem}: {len(ran)} points" + (", median and 10-90 % band" if sampled else ""))
    panel.grid(True, which="both", alpha=0.3)
    if len(cells) <= LEGEND_MAX:  # outside the axes, where it hides no curve
        panel.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     ncol=1 if len(cells) <= 20 else 2)
    figure.tight_layout()
    _save(out, figure, "convergence.png")
    plt.close(figure)


def _log_axis(matplotlib, panel):
    """A log y axis whose ticks read as numbers (0.06, 0.2), not as 6x10^-2."""
    panel.set_yscale("log")
    plain = matplotlib.ticker.FuncFormatter(lambda value, _: f"{value:g}")
    panel.yaxis.set_major_formatter(plain)
    panel.yaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(
        lambda value, _: f"{value:g}" if f"{value:.1e}"[0] in "25" else ""))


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
        red, green, blue, _ = image.cmap(image.norm(np.log10(grid[j, i]))) if values else (1, 1, 1, 1)
        light = 0.299 * red + 0.587 * green + 0.114 * blue > 0.5  # the cell's brightness chooses the label's
        panel.text(i, j, f"{grid[j, i]:.3g}" if values else "failed", ha="center", va="center", fontsize=8,
                   color="k" if light else "w")
    panel.set_xticks(range(len(first)), [f"{v:g}" if isinstance(v, float) else str(v) for v in first])
    panel.set_yticks(range(len(second)), [f"{v:g}" if isinstance(v, float) else str(v) for v in second])
    panel.set_xlabel(cell_axes[0])
    panel.set_ylabel(cell_axes[1])
    figure.colorbar(image, label="log10 final RMS error (deg)")
    panel.set_title("final RMS error (deg)")
    figure.tight_layout()
    _save(out, figure, "heatmap.png")
    plt.close(figure)
