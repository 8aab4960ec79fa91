"""ilc_controller.fmu in a C host (the Reference-FMUs' fmusim), set up with the recipe for C hosts of docs/fmus.md.

fmusim is found through the environment variable ILC_FMI_FMUSIM or in ../shared/tools/fmi-hosts
beside the repository; without it these tests are skipped.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from ilc_fmi.fmu.controller.documentation import C_HOST_RECIPE
from ilc_fmi.laws import law
from ilc_fmi.task.reference_file import read_reference

ROOT = Path(__file__).resolve().parent.parent
RUNS = 10  # full trials, each must end with exit status 0


def _fmusim():
    candidates = [os.environ.get("ILC_FMI_FMUSIM"), ROOT.parent / "shared" / "tools" / "fmi-hosts" / "fmusim"]
    for candidate in filter(None, candidates):
        if Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    return None


FMUSIM = _fmusim()
pytestmark = [
    pytest.mark.skipif(FMUSIM is None,
                       reason="fmusim not found: set ILC_FMI_FMUSIM or provide ../shared/tools/fmi-hosts"),
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the C-host recipe is for Linux"),
]


def readme_recipe():
    """The shell block for C hosts of docs/fmus.md, with PY set to the Python running the tests."""
    text = (ROOT / "docs" / "fmus.md").read_text()
    block = re.search(r"<!-- C-host recipe:.*?-->\s*```sh\n(.*?)```", text, re.S)
    assert block, "docs/fmus.md lost its C-host recipe block"
    lines = [line.strip() for line in block.group(1).splitlines() if line.strip()]
    assert lines == C_HOST_RECIPE.splitlines(), "docs/fmus.md and the FMU's documentation show different recipes"
    return "\n".join([f"PY={sys.executable}"] + lines[1:])


def shared_libpython():
    path = Path(sysconfig.get_config_var("LIBDIR") or "", sysconfig.get_config_var("LDLIBRARY") or "")
    return path.suffix == ".so" or ".so." in path.name


def in_c_host(args, cwd, setup=None, timeout=120):
    """Run fmusim with the recipe's environment (optionally changed by `setup` shell lines)."""
    script = readme_recipe() + "\n" + (setup or "") + '\nexec "$@"'
    return subprocess.run(["bash", "-c", script, "c-host", FMUSIM, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def input_file(controller_reference, tmp_path_factory):
    """q and qd for every sample of the FMU's reference: a plant that lags by a constant 0.01 rad."""
    ref = read_reference(controller_reference)
    path = tmp_path_factory.mktemp("c_host") / "q.csv"
    columns = ["time"] + [f"q[{i}]" for i in range(1, 8)] + [f"qd[{i}]" for i in range(1, 8)]
    np.savetxt(path, np.column_stack([ref.time, ref.q_d - 0.01, ref.qd_d]), delimiter=",",
               header=",".join(columns), comments="", fmt="%.17g")
    return path


@pytest.mark.skipif(not shared_libpython(), reason="this Python has no shared libpython to preload")
def test_full_trials_in_fmusim_exit_cleanly(controller_fmu, controller_reference, input_file, tmp_path):
    ref = read_reference(controller_reference)
    end = repr(float(ref.time[-1]))
    for run in range(RUNS):
        memory = tmp_path / f"m{run}.npy"
        args = ["--interface-type", "cs", "--output-interval", repr(ref.dt), "--stop-time", end,
                "--input-file", str(input_file), "--output-file", str(tmp_path / "out.csv"),
                "--start-value", "memory_out", str(memory), str(controller_fmu)]
        done = in_c_host(args, tmp_path)
        assert done.returncode == 0, f"run {run + 1} of {RUNS}: exit {done.returncode}: {done.stderr[-500:]}"
        learned = np.load(memory)  # terminate ran: the whole trial was computed and the memory written
        assert learned.shape == (len(ref), 7)
    # What it learned: gamma tau_fb for a constant 0.01 rad lag, with the default gains. The update is shifted by
    # the loop delay d: sample n learns from tau_fb[n + d], the last d samples keep their (zero) value, and the
    # sample before them learns from the last tau_fb, which terminate computes from the inputs of the last step
    # (fmusim sets none at the stop time).
    kp = np.array([400.0, 400.0, 400.0, 400.0, 200.0, 100.0, 100.0])
    d = law.DEFAULT_LEARNING_SHIFT
    np.testing.assert_allclose(learned[:-d - 1], np.tile(0.5 * kp * 0.01, (len(ref) - d - 1, 1)), rtol=1e-12)
    assert not learned[-d:].any()


def test_missing_module_names_the_module_and_the_python(controller_fmu, input_file, tmp_path):
    """A Python without casadi, numpy and scipy: a prefix with only the standard library (links), no site-packages."""
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    bare = tmp_path / "bare" / stdlib.relative_to(Path(sys.base_prefix))
    bare.mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name != "site-packages":
            (bare / entry.name).symlink_to(entry)
    prefix = tmp_path / "bare"
    # Nor a venv on PATH (an activated one): the embedded Python finds the pyvenv.cfg beside a `python3` on PATH
    # and takes that venv's packages, PYTHONHOME or not.
    path = os.pathsep.join(d for d in os.environ.get("PATH", "").split(os.pathsep)
                           if d and not (Path(d).parent / "pyvenv.cfg").is_file())
    setup = f"export PYTHONHOME={prefix}\nunset PYTHONPATH\nexport PATH={shlex.quote(path)}"
    args = ["--interface-type", "cs", "--input-file", str(input_file), "--logging-on", str(controller_fmu)]
    done = in_c_host(args, tmp_path, setup)
    assert done.returncode != 0
    message = next((line for line in done.stderr.splitlines() if "needs the Python module" in line), "")
    assert "ilc_controller.fmu needs the Python module 'casadi'" in message, done.stderr[-800:]
    assert f"at {prefix}" in message
    assert "ilc_controller.fmu needs the Python module 'casadi'" in done.stdout  # the FMI log, with logging on
    shutil.rmtree(prefix)
