"""Parameter studies and Monte Carlo over scenario values: `ilc-fmi sweep SWEEP.toml`.

spec: the sweep file; plan: its points; execute: one point as a task, serially or on Dask;
driver: the sweep's folder, resume, progress; table: points.csv; plots: the figures.
"""

from .driver import run_sweep
from .execute import engine_for
from .plan import plan
from .spec import SweepError, load_sweep

__all__ = ["SweepError", "engine_for", "load_sweep", "plan", "run_sweep"]
