"""Progress over a run's trials on a terminal, drawn by rich: the trial under way, how far the whole run is and
the time it has left at its pace so far. Nothing when output is not a terminal: the trial lines then say how far
the run is."""

import sys

from rich.console import Console
from rich.progress import BarColumn, TaskProgressColumn, TextColumn, TimeRemainingColumn
from rich.progress import Progress as Bar


class Progress:
    """`trial(label, left)` gives the update(fraction done) of one trial with `left` trials to come after it.
    The bar counts in trials over the whole run, so its time left is the run's, not the trial's."""

    def __init__(self, stream=None, quiet=False):
        stream = stream or sys.stderr
        self.live = stream.isatty() and not quiet
        self.done = 0  # trials this run has finished
        self.bar = self.task = None
        if self.live:
            self.bar = Bar(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                           TimeRemainingColumn(), TextColumn("left"),
                           console=Console(file=stream, force_terminal=True), transient=True)

    def trial(self, label, left=0):
        def update(fraction):
            if not self.live:
                return
            if fraction >= 1.0:
                self.done += 1
                self.bar.update(self.task, completed=self.done)
                self.bar.stop()  # the trial's line follows; the bar comes back with the next trial
                return
            if self.task is None:
                self.task = self.bar.add_task(label, total=1 + left)
            self.bar.update(self.task, description=label, total=self.done + 1 + left,
                            completed=self.done + fraction)
            self.bar.start()  # after the update: the bar comes back with this trial, not the last one

        return update


class PointsProgress:
    """A bar over a sweep's points on a terminal, with the sweep's time left; nothing otherwise (the points'
    lines say how far it is). Use as a context manager around the points; `done(n)` after each one."""

    def __init__(self, total, stream=None):
        stream = stream or sys.stderr
        self.bar = None
        if stream.isatty() and total:
            self.bar = Bar(TextColumn("points"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                           TimeRemainingColumn(), TextColumn("left"),
                           console=Console(file=stream, force_terminal=True), transient=True)
            self.task = self.bar.add_task("points", total=total)

    def __enter__(self):
        if self.bar is not None:
            self.bar.start()
        return self

    def done(self, n):
        if self.bar is not None:
            self.bar.update(self.task, completed=n)

    def __exit__(self, *_):
        if self.bar is not None:
            self.bar.stop()
