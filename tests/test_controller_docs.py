"""documentation/ inside ilc_controller.fmu: a page for users, and its fmpy example runs as shown."""

import html
import subprocess
import sys
import zipfile

import lxml.html
import numpy as np
import pytest
from iiwa import PARAMETERS

from ilc_fmi.fmu.controller import documentation


@pytest.fixture(scope="module")
def packed(controller_fmu):
    with zipfile.ZipFile(controller_fmu) as z:
        return {name: z.read(name) for name in ("documentation/index.html", "documentation/run_trials.py")}


def test_page_explains_the_law_the_loop_and_the_host(packed):
    page = packed["documentation/index.html"].decode()
    headings = [h.text_content() for h in lxml.html.document_fromstring(page).iter("h2")]
    assert headings == ["Contents", "Use", "What the controller does", "Time, steps and the reference",
                        "The trial loop, step by step", "Variables"]
    text = html.unescape(page)
    for needle in ("tau = tau_ilc + tau_id + tau_fb", "tau_fb    = Kp e + Kd de", "tau_ilc'  = tau_ilc + gamma tau_fb",
                   "memory_in", "memory_out", "fmi2Terminate", 'needsExecutionTool="true"', "PyFMI",
                   "LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "FMU Import", "simulink_extras/FMU Import/FMU",
                   "model IlcTrial", "quintic Hermite"):
        assert needle in text, needle
    for section in ("fmpy &mdash; <span class=\"tested\">Tested</span>",
                    "Simulink &mdash; <span class=\"untested\">Not tested</span>",
                    "A Modelica tool &mdash; <span class=\"untested\">Not tested</span>"):
        assert section in page, section
    assert page.count("<tr><td>nominal.") == len(PARAMETERS)  # every nominal parameter in the folded table


def test_page_shows_the_packed_script_and_that_is_the_source(packed):
    script = packed["documentation/run_trials.py"]
    assert script == documentation.RUN_TRIALS.read_bytes()
    assert html.escape(script.decode()) in packed["documentation/index.html"].decode()


@pytest.mark.parametrize(("step", "samples"), [(None, 301), ("0.002", 151)])
def test_documented_fmpy_script_runs_trials_that_learn(packed, controller_fmu, plant_fmu, tmp_path, step, samples):
    script = tmp_path / "run_trials.py"
    script.write_bytes(packed["documentation/run_trials.py"])  # the FMU's copy, as a user would take it
    args = [sys.executable, str(script), str(controller_fmu), str(plant_fmu), "3"] + ([step] if step else [])
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-1000:]
    lines = [line for line in done.stdout.splitlines() if line.startswith("trial ")]
    assert [line.split(":")[0] for line in lines] == ["trial 0", "trial 1", "trial 2"]
    rms = [float(line.split("RMS ")[1].split()[0]) for line in lines]
    assert rms[2] < rms[1] < rms[0], lines
    for k in (1, 2, 3):
        assert np.load(tmp_path / f"tau_ilc_{k}.npy").shape == (samples, 7)
