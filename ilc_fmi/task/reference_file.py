"""The reference trajectory file: what the controller tracks and the reports compare with.

A CSV file with one header line and one row per sample, all in SI units (s, rad, rad/s, rad/s^2):

    time,q_d[1],...,q_d[n],qd_d[1],...,qd_d[n],qdd_d[1],...,qdd_d[n]

for an arm of n joints (the header says n). Samples are equally spaced from time 0. Values are
written with 17 significant digits, so a read gives back the written numbers bit for bit.
`numpy.genfromtxt(path, delimiter=",", names=True)` and `fmpy.util.read_csv` read it too.

A reference is read only from a regular file of at most MAX_BYTES (about 450 000 samples), so
that a wrong path (a device, a FIFO) is refused at once instead of blocking or filling memory.
"""

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..files.regular import read_regular_file, write_atomically

MAX_BYTES = 256 << 20


def columns(n_joints):
    """The header's column names for n_joints joints."""
    return ["time"] + [f"{s}[{i}]" for s in ("q_d", "qd_d", "qdd_d") for i in range(1, n_joints + 1)]


def _header_joints(header):
    """n when the header's names are columns(n) for some n >= 1, else None."""
    n = (len(header) - 1) // 3
    return n if n >= 1 and header == columns(n) else None


class ReferenceError(ValueError):
    """A reference file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class Reference:
    time: np.ndarray  # (N,)
    q_d: np.ndarray  # (N, n), n joints
    qd_d: np.ndarray  # (N, n)
    qdd_d: np.ndarray  # (N, n)

    @property
    def dt(self):
        return float(self.time[1] - self.time[0])

    @property
    def n_joints(self):
        return self.q_d.shape[1]

    def __len__(self):
        return len(self.time)


def write_reference(path, reference):
    data = np.column_stack([reference.time, reference.q_d, reference.qd_d, reference.qdd_d])
    header = ",".join(columns(reference.n_joints))
    write_atomically(path, lambda f: np.savetxt(f, data, delimiter=",", header=header, comments="", fmt="%.17g"))


def read_reference(path, n_joints=None):
    """The reference in `path`, of as many joints as its header names; with n_joints given, it must have those."""
    path = Path(path)
    try:
        text = read_regular_file(path, MAX_BYTES).decode("utf-8")
    except OSError as err:
        raise ReferenceError(f"{path}: cannot read the reference: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ReferenceError(f"{path}: not a UTF-8 text file ({err.reason} at byte {err.start})") from None
    with io.StringIO(text) as f:
        found = _header_joints(f.readline().strip().split(","))
        if found is None and n_joints is None:
            raise ReferenceError(f"{path}: header is not 'time,q_d[1],...,q_d[n],qd_d[1],...,qdd_d[n]' for n joints")
        if found is None:
            raise ReferenceError(f"{path}: header is not 'time,q_d[1],...' with {1 + 3 * n_joints} columns")
        if n_joints is not None and found != n_joints:
            raise ReferenceError(f"{path}: reference has {found} joints, expected {n_joints}")
        try:
            data = np.loadtxt(f, delimiter=",", ndmin=2)
        except ValueError as err:
            raise ReferenceError(f"{path}: cannot read the reference: {err}") from None
    n = found
    if data.shape[0] < 2 or data.shape[1] != 1 + 3 * n:
        raise ReferenceError(f"{path}: expected at least 2 rows of {1 + 3 * n} values, got {data.shape}")
    if not np.all(np.isfinite(data)):
        row = int(np.argwhere(~np.isfinite(data))[0, 0]) + 2
        raise ReferenceError(f"{path}: non-finite value on line {row}")
    time = data[:, 0]
    steps = np.diff(time)
    if time[0] != 0.0 or np.any(steps <= 0) or np.ptp(steps) > 1e-9 * steps[0] + 1e-12:
        raise ReferenceError(f"{path}: time must start at 0 and be equally spaced")
    return Reference(time, data[:, 1 : 1 + n], data[:, 1 + n : 1 + 2 * n], data[:, 1 + 2 * n :])
