"""Running trials: the master that drives both FMUs, `simulate`, the results folder, the report, progress."""
