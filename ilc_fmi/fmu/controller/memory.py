"""The learning memory: tau_ilc of one trial, handed from a trial to the next in a file.

Format: a NumPy `.npy` file (numpy.save, no pickle), float64, shape (N, n): row k is tau_ilc in
N.m at reference sample k (time k dt), column i is joint i + 1, N the reference length and n its
number of joints.
`numpy.load(path)` reads it.

Reading checks the header (dtype, shape) against the reference before any array is made, and
reads only a regular file no larger than that shape needs, so a wrong path (a device, a FIFO)
or a header claiming a huge array is refused with a message, never run out of memory on.
Writes are atomic (`files.write_atomically`): a trial killed while writing leaves the previous
memory intact; a non-finite tau_ilc is refused before anything is written.

numpy only, so that the module can be bundled into the FMU as it is.
"""

import io

import numpy as np

from ...files.regular import read_regular_file, write_atomically

IIWA_JOINTS = 7  # what callers that do not pass n_joints get: the iiwa's, as before arms were an input
MAX_HEADER_BYTES = 4096  # numpy.save writes 128 bytes for a 2-D float64 array


class LearningMemoryError(ValueError):
    """A memory file that cannot be used; the message names the file and the problem."""


def memory_bytes(n_samples, n_joints):
    """The largest memory file of n_samples of n_joints."""
    return MAX_HEADER_BYTES + 8 * n_joints * n_samples


def read_memory(path, n_samples, n_joints=IIWA_JOINTS):
    """tau_ilc from a memory file, checked against the reference's length n_samples and its number of joints."""
    return parse_memory(lambda limit: read_regular_file(path, limit), n_samples, path, n_joints)


def parse_memory(read, n_samples, path, n_joints=IIWA_JOINTS):
    """tau_ilc from read(the largest size allowed) -> the bytes of the memory file `path`, checked as read_memory."""
    try:
        data = read(memory_bytes(n_samples, n_joints))
    except FileNotFoundError:
        raise LearningMemoryError(f"{path}: learning memory not found") from None
    except OSError as err:
        raise LearningMemoryError(f"{path}: cannot read the learning memory: {err.strerror}") from None
    stream = io.BytesIO(data)
    try:
        major, _ = np.lib.format.read_magic(stream)
        read_header = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
        shape, fortran_order, dtype = read_header(stream)
    except (ValueError, EOFError) as err:
        raise LearningMemoryError(f"{path}: not a NumPy .npy learning memory ({err})") from None
    if dtype != np.float64:
        raise LearningMemoryError(f"{path}: learning memory must be float64, got {dtype}")
    if len(shape) != 2:
        raise LearningMemoryError(f"{path}: learning memory must be 2-D (N, {n_joints}), got shape {shape}")
    if shape[1] != n_joints:
        raise LearningMemoryError(f"{path}: learning memory has {shape[1]} joint columns, expected {n_joints}")
    if shape[0] != n_samples:
        raise LearningMemoryError(f"{path}: learning memory has {shape[0]} samples, the reference has {n_samples}")
    try:
        stream.seek(0)
        tau_ilc = np.load(stream, allow_pickle=False)
    except (ValueError, EOFError) as err:
        raise LearningMemoryError(f"{path}: not a NumPy .npy learning memory ({err})") from None
    _check_finite(path, tau_ilc)
    return np.ascontiguousarray(tau_ilc) if fortran_order else tau_ilc


def write_memory(path, tau_ilc):
    """Write tau_ilc (N, n) atomically to path, n >= 1 joints."""
    tau_ilc = np.ascontiguousarray(tau_ilc, dtype=np.float64)
    if tau_ilc.ndim != 2 or tau_ilc.shape[1] < 1:
        raise LearningMemoryError(f"{path}: tau_ilc must have shape (N, n) for n >= 1 joints, got {tau_ilc.shape}")
    _check_finite(path, tau_ilc, "not written: ")
    try:
        write_atomically(path, lambda f: np.save(f, tau_ilc, allow_pickle=False))
    except OSError as err:
        raise LearningMemoryError(f"{path}: cannot write the learning memory: {err.strerror}") from None


def _check_finite(path, tau_ilc, prefix=""):
    bad = ~np.isfinite(tau_ilc)
    if bad.any():
        n, i = np.argwhere(bad)[0]
        raise LearningMemoryError(f"{path}: {prefix}non-finite value {tau_ilc[n, i]} at sample {n}, joint {i + 1}")
