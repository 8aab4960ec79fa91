"""FMU importers that nobody on this project wrote, for tests and benchmarks: the Reference-FMUs `fmusim`, the
FMU Compliance Checker, Wine for the win64 binary, and a small C host (hosts/cs_host.c) built natively or for
Windows. Each finder returns None with the reason where the tool is absent, so that callers can skip."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
HOST_SOURCE = Path(__file__).with_name("hosts") / "cs_host.c"
FMI_HEADERS = ROOT / "fmu_src" / "include"  # the standard's FMI 2.0 and 3.0 headers
# $ILC_FMI_HOSTS, else the shared folder beside the project (see its README)
HOSTS_DIR = Path(os.environ.get("ILC_FMI_HOSTS") or ROOT.parent / "shared" / "tools" / "fmi-hosts")
STEP = 9.8 / 9664


def host_tool(name: str) -> tuple[Path | None, str]:
    """(path, "") of fmusim or fmuCheck.linux64 in HOSTS_DIR, or (None, why not)."""
    path = HOSTS_DIR / name
    if path.is_file() and os.access(path, os.X_OK):
        return path, ""
    return None, f"{name} not found in {HOSTS_DIR} (set ILC_FMI_HOSTS to the folder that holds it)"


def wine() -> tuple[list[str] | None, str]:
    """The command that runs a 64-bit Windows program ($ILC_FMI_WINE, Debian's wine64, or wine on PATH)."""
    for candidate in (os.environ.get("ILC_FMI_WINE"), "/usr/lib/wine/wine64", shutil.which("wine64"),
                      shutil.which("wine")):
        if candidate and Path(candidate).is_file():
            return [candidate], ""
    return None, "Wine not installed (Debian: apt-get install -y --no-install-recommends wine64)"


def zig() -> tuple[list[str] | None, str]:
    from ilc_fmi.fmu import toolchain

    if not toolchain.zig_available():
        return None, "zig not installed (pip install ziglang)"
    return [sys.executable, "-m", "ziglang", "cc"], ""


def build_host(out_dir: Path, windows: bool, source: Path = HOST_SOURCE) -> Path:
    """Compile a host of hosts/ (default cs_host.c, an FMI 2.0 and 3.0 co-simulation host of the plant) for Linux
    or for Windows."""
    if windows:
        command, why = zig()
        if command is None:
            raise RuntimeError(why)
        program = out_dir / f"{source.stem}.exe"
        command = [*command, "-target", "x86_64-windows-gnu", "-g0", "-s"]
        libraries = []
    else:
        command, program, libraries = [os.environ.get("CC", "cc")], out_dir / source.stem, ["-ldl"]
    subprocess.run([*command, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{FMI_HEADERS}",
                    str(source), "-o", str(program), *libraries], check=True, capture_output=True)
    return program


def swing_torques(seconds: float) -> np.ndarray:
    """The computed torque (the default plant's RNEA: the arm file's values) of a 0.5 Hz 1 - cos swing of every
    joint about the home posture, one row per step of STEP: an open-loop profile that moves the default plant
    gently."""
    import iiwa as P
    from iiwa import IIWA, dynamics_functions

    rnea = dynamics_functions()["rnea"]
    p = P.file_parameter_vector()
    t = (np.arange(round(seconds / STEP)) + 0.5) * STEP
    amplitude, w = np.array([0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3]), 2 * np.pi * 0.5
    q = IIWA.home + amplitude * (1 - np.cos(w * t))[:, None]
    qd = amplitude * w * np.sin(w * t)[:, None]
    qdd = amplitude * w**2 * np.cos(w * t)[:, None]
    return np.array([np.array(rnea(q[k], qd[k], qdd[k], p)).ravel() for k in range(len(t))])


def run_host(command: list[str], library: Path, guid: str, torques: Path, output: Path, cwd: Path):
    """Run cs_host on an FMU binary; return (q per step as an array (steps, 7), wall seconds of its stepping loop)."""
    env = dict(os.environ, WINEDEBUG="-all")
    completed = subprocess.run([*command, str(library), guid, repr(STEP), str(torques), str(output)],
                               cwd=cwd, capture_output=True, text=True, timeout=600, env=env)
    if completed.returncode != 0:
        raise RuntimeError(f"cs_host failed ({completed.returncode}): {completed.stderr.strip()}")
    seconds = float(completed.stdout.split()[-1])
    return np.loadtxt(Path(cwd) / output, delimiter=",", skiprows=1)[:, 1:], seconds
