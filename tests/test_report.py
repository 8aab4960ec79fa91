"""The figures and the per-trial figures behind them: every plot written, one curve per trial, numbers that agree."""

import numpy as np
from iiwa import kinematics_functions
from PIL import Image

from ilc_fmi.run import report, results
from ilc_fmi.run.simulate import simulate


def quiet(*_):
    pass


def test_every_plot_is_written_and_the_summary_holds_what_they_show(make_short_archive, tmp_path):
    out = tmp_path / "out"
    summary = simulate(make_short_archive(), out=out, trials=3, echo=quiet)
    for name in report.PLOTS:
        with Image.open(out / name) as image:
            assert image.format == "PNG" and min(image.size) > 300, name
    first, learned = summary["trials"][0], summary["trials"][2]
    assert first["rms_tau_ilc_Nm"] == [0.0] * 7 and max(learned["max_abs_tau_ilc_Nm"]) > 0  # trial 0 learns nothing
    _, signals = results.read_signals(results.trial_file(out, 2))
    np.testing.assert_allclose(learned["rms_tau_fb_Nm"], np.sqrt(np.mean(signals["tau_fb"] ** 2, axis=0)), rtol=1e-9)
    # the tool point error, from the plant's q and the forward kinematics
    pose, _ = kinematics_functions()
    tool = np.array(pose.map(len(signals["q"]))(signals["q"].T)[0]).T
    tool_d = np.array(pose.map(len(signals["q"]))(signals["q_d"].T)[0]).T
    error_mm = 1000 * np.linalg.norm(tool - tool_d, axis=1)
    assert abs(learned["max_tool_error_mm"] - error_mm.max()) < 1e-6  # the CSV keeps q to 12 digits


def test_one_trial_is_drawn_once():
    first = {"trial": 0}
    curves = report.RunCurves(time=None, q_d=None, first=first, last=first, tau_ilc={}, tool_d=None, tool={})
    assert [label for _, _, label in report._trials_shown(curves)] == ["trial 0"]
    curves.last = {"trial": 4}
    assert [label for _, _, label in report._trials_shown(curves)] == ["trial 0", "trial 4"]


def test_a_hundred_trials_still_draw_readable_figures(tmp_path):
    import warnings

    n, samples = 100, 200
    trials = [{"trial": k, "max_abs_error_deg": [1.0 / (k + 1)] * 7, "rms_error_deg": [0.5 / (k + 1)] * 7,
               "rms_tau_fb_Nm": [1.0] * 7, "rms_tau_ilc_Nm": [1.0] * 7, "max_tool_error_mm": 1.0,
               "rms_tool_error_mm": 0.5} for k in range(n)]
    signals = {"q": np.zeros((samples, 7)), "e": np.zeros((samples, 7)), "trial": 0}
    curves = report.RunCurves(time=np.linspace(0, 1, samples), q_d=np.zeros((samples, 7)), first=signals,
                              last=dict(signals, trial=n - 1), tau_ilc={k: np.zeros((samples, 7)) for k in range(1, n)},
                              tool_d=np.zeros((samples, 3)),
                              tool={0: np.zeros((samples, 3)), n - 1: np.zeros((samples, 3))})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib warns when a legend or the ticks no longer fit
        with results.RunFolder(tmp_path) as folder:
            folder.start("many.ssp", "", keep_previous=False)
            report.plot_run(folder, {"scenario": "many", "settings": {}, "trials": trials}, curves)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(report.PLOTS + (results.MANIFEST,))


def test_the_tool_path_is_drawn_in_all_three_planes_with_its_error_along_each_axis(tmp_path, monkeypatch):
    import matplotlib.figure

    drawn, save = {}, matplotlib.figure.Figure.savefig

    def record(figure, target, **options):
        drawn[figure._suptitle.get_text()] = [(ax.get_xlabel(), ax.get_ylabel(), {line.get_label(): line.get_ydata()
                                               for line in ax.get_lines()}) for ax in figure.axes]
        save(figure, target, **options)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    samples = 50
    t = np.linspace(0, 1, samples)
    tool_d = np.column_stack([np.cos(t), np.sin(t), 0.4 + 0 * t])
    off = tool_d + [0.0, 0.0, -0.05]  # below the path: seen in XZ and YZ only
    trials = [{"trial": k, "max_abs_error_deg": [1.0] * 7, "rms_error_deg": [0.5] * 7, "rms_tau_fb_Nm": [1.0] * 7,
               "rms_tau_ilc_Nm": [1.0] * 7, "max_tool_error_mm": 50.0, "rms_tool_error_mm": 50.0} for k in (0, 1)]
    signals = {"q": np.zeros((samples, 7)), "e": np.zeros((samples, 7)), "trial": 0}
    curves = report.RunCurves(time=t, q_d=np.zeros((samples, 7)), first=signals, last=dict(signals, trial=1),
                              tau_ilc={1: np.zeros((samples, 7))}, tool_d=tool_d, tool={0: off, 1: tool_d})
    with results.RunFolder(tmp_path) as folder:
        folder.start("path.ssp", "", keep_previous=False)
        report.plot_run(folder, {"scenario": "path", "settings": {}, "trials": trials}, curves)
    panels = drawn["path: tool point path in the base frame"]
    assert [(x, y) for x, y, _ in panels] == [("x (mm)", "y (mm)"), ("x (mm)", "z (mm)"), ("y (mm)", "z (mm)"),
                                               ("t (s)", "tool point error (mm)")]
    assert all(list(lines) == ["desired", "trial 0", "trial 1"] for _, _, lines in panels[:3])
    np.testing.assert_allclose(panels[1][2]["trial 0"], 1000 * off[:, 2])  # the XZ plane shows the drop
    along = panels[3][2]
    assert list(along) == [f"trial {k}, {axis}" for k in (0, 1) for axis in "xyz"]
    np.testing.assert_allclose(along["trial 0, z"], -50.0)
    np.testing.assert_allclose(along["trial 0, x"], 0.0, atol=1e-12)
