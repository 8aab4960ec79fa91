"""Tasks for the sweep tests that the Dask workers import (this folder is on their path)."""

import os
from pathlib import Path

from ilc_fmi.sweep.execute import run_point


def dies_once(archive, out, overrides, resume=False, ship_back=False, signals=False, trusted_laws=()):
    """The first point to start kills its worker process; every later attempt runs as usual."""
    marker = Path(out).parent / "a-worker-died"
    try:
        marker.touch(exist_ok=False)
    except FileExistsError:
        return run_point(archive, out, overrides, resume, ship_back, signals, trusted_laws)
    os._exit(1)
