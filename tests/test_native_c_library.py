"""The native controller's C library (fmu_src/controller: files, npy, reference_csv, q_filter, resample)
against the Python modules it reproduces: same bytes, same numbers, same messages.

The library is built once per session with the project's toolchain and called through ctypes; a small C
file written here exports the functions, which the FMU build keeps hidden.
"""

import ctypes
import io
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from cpu_dispatch import baseline_environment

from ilc_fmi.fmu import toolchain
from ilc_fmi.fmu.controller import memory, resample
from ilc_fmi.fmu.controller.memory import LearningMemoryError
from ilc_fmi.laws import law
from ilc_fmi.task.reference_file import Reference, ReferenceError, columns, read_reference, write_reference

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER_SOURCES = ROOT / "fmu_src" / "controller"
LIBRARY_FILES = ["files.c", "npy.c", "reference_csv.c", "q_filter.c", "resample.c"]
HEADERS = ["files.h", "npy.h", "reference_csv.h", "q_filter.h", "resample.h"]
MSG_SIZE = 1024
DT = 9.8 / 9664  # the ellipse reference's step

# Exports for the tests. It includes q_filter.c itself to reach the filter design, which is static there.
EXPORTS_C = textwrap.dedent("""
    #include <stdlib.h>
    #include "files.h"
    #include "npy.h"
    #include "reference_csv.h"
    #include "resample.h"
    #include "q_filter.c"
    #define EXPORT __attribute__((visibility("default")))
    EXPORT int t_files_read_regular(const char *path, size_t max_bytes, char **data, size_t *size, int *not_found,
                                    char *msg, size_t msg_size)
    { return files_read_regular(path, max_bytes, data, size, not_found, msg, msg_size); }
    EXPORT int t_files_write_atomically(const char *path, const void *data, size_t size, char *msg, size_t msg_size)
    { return files_write_atomically(path, data, size, msg, msg_size); }
    EXPORT int t_npy_read_memory(const char *path, size_t n_joints, size_t max_rows, double **tau_ilc,
                                 size_t *n_rows, char *msg, size_t msg_size)
    { return npy_read_memory(path, n_joints, max_rows, tau_ilc, n_rows, msg, msg_size); }
    EXPORT int t_npy_write_memory(const char *path, const double *tau_ilc, size_t n_rows, size_t n_joints, char *msg,
                                  size_t msg_size)
    { return npy_write_memory(path, tau_ilc, n_rows, n_joints, msg, msg_size); }
    EXPORT int t_reference_read(const char *path, size_t n_joints, Reference *ref, char *msg, size_t msg_size)
    { return reference_read(path, n_joints, ref, msg, msg_size); }
    EXPORT void t_reference_free(Reference *ref) { reference_free(ref); }
    EXPORT int t_q_filter_apply(double *x, size_t n, size_t columns, double cutoff, double dt, char *msg,
                                size_t msg_size)
    { return q_filter_apply(x, n, columns, cutoff, dt, msg, msg_size); }
    EXPORT void t_q_filter_design(double cutoff, double dt, double *b, double *a, double *zi)
    {
        Butterworth2 filter;
        int k;
        design(cutoff, dt, &filter);
        for (k = 0; k < 3; k++) { b[k] = filter.b[k]; a[k] = filter.a[k]; }
        zi[0] = filter.zi[0];
        zi[1] = filter.zi[1];
    }
    EXPORT size_t t_resample_grid_count(double duration, double h) { return resample_grid_count(duration, h); }
    EXPORT void t_resample_hermite5(double dt, size_t n, size_t columns, const double *q, const double *qd,
                                    const double *qdd, double h, size_t m, double *q_out, double *qd_out,
                                    double *qdd_out)
    { resample_hermite5(dt, n, columns, q, qd, qdd, h, m, q_out, qd_out, qdd_out); }
    EXPORT void t_free(void *p) { free(p); }
""")

c_double_p = ctypes.POINTER(ctypes.c_double)


class CReference(ctypes.Structure):
    _fields_ = [("n", ctypes.c_size_t), ("dt", ctypes.c_double), ("time", c_double_p), ("q_d", c_double_p),
                ("qd_d", c_double_p), ("qdd_d", c_double_p)]


def _copy_sources(directory):
    directory.mkdir(parents=True, exist_ok=True)
    for name in LIBRARY_FILES + HEADERS:
        shutil.copy(CONTROLLER_SOURCES / name, directory / name)
    shutil.copy(ROOT / "fmu_src" / "common" / "internal_names.h", directory / "internal_names.h")
    return directory


@pytest.fixture(scope="session")
def lib(tmp_path_factory):
    if not toolchain.available("linux-x86_64"):
        pytest.skip("builds and loads a Linux x86-64 library")
    sources = _copy_sources(tmp_path_factory.mktemp("c_library_sources"))
    (sources / "test_exports.c").write_text(EXPORTS_C)
    output = tmp_path_factory.mktemp("c_library") / "libcontroller_test.so"
    names = [n for n in LIBRARY_FILES if n != "q_filter.c"] + ["test_exports.c"]
    toolchain.compile_library("linux-x86_64", sources, names, output)
    library = ctypes.CDLL(str(output))
    size_t, char_p, int_p = ctypes.c_size_t, ctypes.c_char_p, ctypes.POINTER(ctypes.c_int)
    signatures = {
        "t_files_read_regular": [char_p, size_t, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(size_t), int_p,
                                 char_p, size_t],
        "t_files_write_atomically": [char_p, ctypes.c_void_p, size_t, char_p, size_t],
        "t_npy_read_memory": [char_p, size_t, size_t, ctypes.POINTER(c_double_p), ctypes.POINTER(size_t), char_p,
                              size_t],
        "t_npy_write_memory": [char_p, c_double_p, size_t, size_t, char_p, size_t],
        "t_reference_read": [char_p, size_t, ctypes.POINTER(CReference), char_p, size_t],
        "t_q_filter_apply": [c_double_p, size_t, size_t, ctypes.c_double, ctypes.c_double, char_p, size_t],
        "t_q_filter_design": [ctypes.c_double, ctypes.c_double, c_double_p, c_double_p, c_double_p],
        "t_resample_grid_count": [ctypes.c_double, ctypes.c_double],
        "t_resample_hermite5": [ctypes.c_double, size_t, size_t, c_double_p, c_double_p, c_double_p,
                                ctypes.c_double, size_t, c_double_p, c_double_p, c_double_p],
    }
    for name, argtypes in signatures.items():
        getattr(library, name).argtypes = argtypes
        getattr(library, name).restype = ctypes.c_int
    library.t_resample_grid_count.restype = size_t
    library.t_reference_free.restype = None
    library.t_resample_hermite5.restype = None
    library.t_q_filter_design.restype = None
    library.t_free.argtypes = [ctypes.c_void_p]
    library.t_free.restype = None
    library.path = output
    return library


def _ptr(array):
    return array.ctypes.data_as(c_double_p)


def c_read_memory(lib, path, max_rows, n_joints=7):
    data, rows, msg = c_double_p(), ctypes.c_size_t(), ctypes.create_string_buffer(MSG_SIZE)
    if lib.t_npy_read_memory(str(path).encode(), n_joints, max_rows, ctypes.byref(data), ctypes.byref(rows), msg,
                             MSG_SIZE):
        assert not data
        return None, msg.value.decode()
    try:
        return np.ctypeslib.as_array(data, shape=(rows.value, n_joints)).copy(), ""
    finally:
        lib.t_free(data)


def c_write_memory(lib, path, tau_ilc):
    tau_ilc = np.ascontiguousarray(tau_ilc, dtype=np.float64)
    msg = ctypes.create_string_buffer(MSG_SIZE)
    result = lib.t_npy_write_memory(str(path).encode(), _ptr(tau_ilc), len(tau_ilc), tau_ilc.shape[1], msg,
                                    MSG_SIZE)
    return result, msg.value.decode()


def c_read_reference(lib, path, n_joints=7):
    ref, msg = CReference(), ctypes.create_string_buffer(MSG_SIZE)
    if lib.t_reference_read(str(path).encode(), n_joints, ctypes.byref(ref), msg, MSG_SIZE):
        assert not ref.time and not ref.q_d
        return None, msg.value.decode()
    try:
        n = ref.n
        arrays = [np.ctypeslib.as_array(ref.time, shape=(n,)).copy()]
        arrays += [np.ctypeslib.as_array(p, shape=(n, n_joints)).copy() for p in (ref.q_d, ref.qd_d, ref.qdd_d)]
        assert ref.dt == arrays[0][1] - arrays[0][0]
        return Reference(*arrays), ""
    finally:
        lib.t_reference_free(ctypes.byref(ref))
        lib.t_reference_free(ctypes.byref(ref))  # twice is safe


def python_message(function, *args):
    with pytest.raises((LearningMemoryError, ReferenceError)) as error:
        function(*args)
    return str(error.value)


def with_timeout(function, seconds=5.0):
    """function() in a thread: a read that blocks (a FIFO, /dev/zero) fails the test instead of hanging it."""
    outcome = []
    thread = threading.Thread(target=lambda: outcome.append(function()), daemon=True)
    thread.start()
    thread.join(seconds)
    assert outcome, f"blocked for more than {seconds} s"
    return outcome[0]


def same_bits(a, b):
    """Equal to the last bit. Between C and Python this holds on any CPU only for what both compute exactly:
    bytes written and read, decimal text parsed (both round correctly), and IEEE +-*/ in the same order
    (the C code is built with -ffp-contract=off; numpy's elementwise SIMD paths round as scalar code)."""
    a, b = np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)
    return a.shape == b.shape and a.view(np.uint64).tobytes() == b.view(np.uint64).tobytes()


# ---- learning memory (npy.c, files.c) ----

@pytest.mark.parametrize("rows", [1, 3, 9665, 100000])
def test_written_memory_is_numpy_save_byte_for_byte(lib, tmp_path, rows):
    tau_ilc = np.random.default_rng(rows).normal(scale=10.0, size=(rows, 7))
    tau_ilc[0, 0] = -0.0
    expected = io.BytesIO()
    np.save(expected, tau_ilc, allow_pickle=False)
    path = tmp_path / "tau_ilc.npy"
    assert c_write_memory(lib, path, tau_ilc) == (0, "")
    assert path.read_bytes() == expected.getvalue()
    assert [p.name for p in tmp_path.iterdir()] == ["tau_ilc.npy"]
    back, msg = c_read_memory(lib, path, rows)
    assert msg == "" and same_bits(back, tau_ilc)


def test_written_memory_replaces_the_old_one_with_the_umask_permissions(lib, tmp_path):
    path = tmp_path / "tau_ilc.npy"
    memory.write_memory(path, np.ones((5, 7)))
    old_umask = os.umask(0o027)
    try:
        assert c_write_memory(lib, path, np.full((4, 7), 2.0)) == (0, "")
        assert c_write_memory(lib, tmp_path / "new.npy", np.full((4, 7), 3.0)) == (0, "")
    finally:
        os.umask(old_umask)
    np.testing.assert_array_equal(memory.read_memory(path, 4), np.full((4, 7), 2.0))
    assert stat.S_IMODE(os.stat(tmp_path / "new.npy").st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.npy", "tau_ilc.npy"]


@pytest.mark.parametrize("layout", ["C", "F", "version 2.0", "version 3.0"])
def test_reads_numpy_files_bit_exactly(lib, tmp_path, layout):
    tau_ilc = np.random.default_rng(7).normal(size=(123, 7))
    path = tmp_path / "tau_ilc.npy"
    if layout == "C":
        np.save(path, tau_ilc)
    elif layout == "F":
        np.save(path, np.asfortranarray(tau_ilc))
        assert b"'fortran_order': True" in path.read_bytes()[:128]
    else:
        with open(path, "wb") as f:
            np.lib.format.write_array(f, tau_ilc, version=(int(layout[-3]), 0))
    back, msg = c_read_memory(lib, path, 123)
    assert msg == "" and same_bits(back, tau_ilc)
    assert same_bits(back, memory.read_memory(path, 123))
    back, msg = c_read_memory(lib, path, 1000)  # max_rows is a bound, not the expected length
    assert msg == "" and same_bits(back, tau_ilc)


def _save(path, array):
    np.save(path, array)
    return path


BAD_MEMORIES = {
    "float32": lambda p: _save(p, np.zeros((5, 7), np.float32)),
    "int32": lambda p: _save(p, np.zeros((5, 7), np.int32)),
    "big-endian": lambda p: _save(p, np.zeros((5, 7), ">f8")),
    "1-D": lambda p: _save(p, np.zeros(7)),
    "3-D": lambda p: _save(p, np.zeros((5, 7, 1))),
    "6 joints": lambda p: _save(p, np.zeros((5, 6))),
    "nan": lambda p: _save(p, np.where(np.arange(35).reshape(5, 7) == 17, np.nan, 1.0)),
    "-inf": lambda p: _save(p, np.where(np.arange(35).reshape(5, 7) == 34, -np.inf, 1.0)),
    "fortran inf": lambda p: _save(p, np.asfortranarray(np.where(np.arange(35).reshape(5, 7) == 8, np.inf, 1.0))),
    "larger than allowed": lambda p: _save(p, np.zeros((200, 7))),
}


@pytest.mark.parametrize("case", BAD_MEMORIES)
def test_bad_memories_are_refused_with_python_s_message(lib, tmp_path, case):
    path = BAD_MEMORIES[case](tmp_path / f"{case}.npy")
    back, msg = c_read_memory(lib, path, 5)
    assert back is None
    assert msg == python_message(memory.read_memory, str(path), 5)


@pytest.mark.parametrize("case", ["truncated", "longer", "garbage", "empty", "bad version", "bad header", "no magic"])
def test_files_that_are_not_npy_are_refused(lib, tmp_path, case):
    path = tmp_path / "tau_ilc.npy"
    np.save(path, np.ones((5, 7)))
    data = path.read_bytes()
    data = {
        "truncated": data[:-8], "longer": data + b"\0" * 8, "garbage": os.urandom(300), "empty": b"",
        "bad version": data[:6] + b"\x04\x00" + data[8:],
        "bad header": data.replace(b"'shape'", b"'shapf'"), "no magic": b"NUMPY!" + data[6:],
    }[case]
    path.write_bytes(data)
    back, msg = c_read_memory(lib, path, 5)
    prefix = f"{path}: not a NumPy .npy learning memory ("
    assert back is None and msg.startswith(prefix) and msg.endswith(")"), msg
    if case != "longer":  # numpy ignores bytes after the array; the C reader wants the exact size
        assert python_message(memory.read_memory, str(path), 5).startswith(prefix)


def test_only_little_endian_float64_is_read(lib, tmp_path):
    path = tmp_path / "native.npy"
    path.write_bytes(np.lib.format.magic(1, 0) + np.uint16(118).tobytes()
                     + b"{'descr': '=f8', 'fortran_order': False, 'shape': (1, 7), }".ljust(117) + b"\n"
                     + np.zeros(7).tobytes())
    assert c_read_memory(lib, path, 5) == (None, f"{path}: learning memory must be float64, got =f8")


def test_no_samples_and_more_samples_than_allowed(lib, tmp_path):
    path = _save(tmp_path / "empty.npy", np.zeros((0, 7)))
    assert c_read_memory(lib, path, 5) == (None, f"{path}: learning memory has no samples")
    path = _save(tmp_path / "long.npy", np.zeros((6, 7)))
    assert c_read_memory(lib, path, 6)[1] == ""
    assert c_read_memory(lib, path, 5) == (None, f"{path}: learning memory has 6 samples, more than the 5 allowed")


def test_a_header_claiming_a_huge_array_is_refused_at_once(lib, tmp_path):
    path = tmp_path / "huge.npy"
    path.write_bytes(np.lib.format.magic(1, 0) + np.uint16(118).tobytes()
                     + b"{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000000, 7), }".ljust(117)
                     + b"\n" + np.zeros(7).tobytes())
    start = time.perf_counter()
    back, msg = c_read_memory(lib, path, 10**6)
    assert time.perf_counter() - start < 0.5
    assert msg == f"{path}: learning memory has 1000000000000000 samples, more than the 1000000 allowed"
    back, msg = c_read_memory(lib, path, 2**60)  # allowed, but the file does not hold it
    assert msg == f"{path}: not a NumPy .npy learning memory (56 bytes of data, the shape needs 56000000000000000)"
    path.write_bytes(np.lib.format.magic(1, 0) + np.uint16(118).tobytes()  # 2**62 * 56 overflows
                     + (b"{'descr': '<f8', 'fortran_order': False, 'shape': (%d, 7), }" % 2**62).ljust(117)
                     + b"\n" + np.zeros(7).tobytes())
    back, msg = c_read_memory(lib, path, 2**63)
    assert msg == f"{path}: not a NumPy .npy learning memory (56 bytes of data, the shape needs more)"


def test_missing_and_special_files_are_refused_without_blocking(lib, tmp_path):
    fifo = tmp_path / "fifo.npy"
    os.mkfifo(fifo)
    for path in (tmp_path / "missing.npy", fifo, Path("/dev/zero"), tmp_path):
        back, msg = with_timeout(lambda path=path: c_read_memory(lib, path, 5))
        assert back is None and msg == python_message(memory.read_memory, str(path), 5)
    assert msg.endswith(": cannot read the learning memory: not a regular file (directory)")


def test_thousands_separators_in_the_size_message(lib, tmp_path):
    path = _save(tmp_path / "big.npy", np.zeros((20000, 7)))
    back, msg = c_read_memory(lib, path, 100)
    assert msg == python_message(memory.read_memory, str(path), 100)
    assert msg.endswith("1,120,128 bytes, larger than the 9,696 allowed")


def test_a_non_finite_memory_is_not_written(lib, tmp_path):
    path = tmp_path / "tau_ilc.npy"
    memory.write_memory(path, np.ones((5, 7)))
    for value, at in ((np.nan, (3, 6)), (np.inf, (0, 0)), (-np.inf, (4, 2))):
        tau_ilc = np.ones((5, 7))
        tau_ilc[at] = value
        assert c_write_memory(lib, path, tau_ilc) == (-1, python_message(memory.write_memory, str(path), tau_ilc))
    np.testing.assert_array_equal(memory.read_memory(path, 5), np.ones((5, 7)))


def test_only_regular_files_are_replaced(lib, tmp_path):
    fifo = tmp_path / "fifo.npy"
    os.mkfifo(fifo)
    target = tmp_path / "target.npy"
    memory.write_memory(target, np.ones((5, 7)))
    link = tmp_path / "link.npy"
    link.symlink_to(target)
    for path in (fifo, link, Path("/dev/null"), tmp_path):
        result, msg = with_timeout(lambda path=path: c_write_memory(lib, path, np.zeros((5, 7))))
        assert result == -1 and msg == python_message(memory.write_memory, str(path), np.zeros((5, 7)))
    assert msg.endswith("is a directory, not a regular file: not replaced")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and link.is_symlink()
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    np.testing.assert_array_equal(memory.read_memory(target, 5), np.ones((5, 7)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo.npy", "link.npy", "target.npy"]


def test_a_failed_write_leaves_no_temporary_file_and_the_old_memory(lib, tmp_path):
    path = tmp_path / "missing" / "tau_ilc.npy"
    result, msg = c_write_memory(lib, path, np.ones((5, 7)))
    assert (result, msg) == (-1, python_message(memory.write_memory, str(path), np.ones((5, 7))))
    assert msg.endswith(": cannot write the learning memory: No such file or directory")
    if os.geteuid() == 0:
        return  # root writes into a read-only directory
    directory = tmp_path / "read-only"
    directory.mkdir()
    path = directory / "tau_ilc.npy"
    memory.write_memory(path, np.ones((5, 7)))
    directory.chmod(0o555)
    try:
        result, msg = c_write_memory(lib, path, np.zeros((5, 7)))
        assert (result, msg) == (-1, python_message(memory.write_memory, str(path), np.zeros((5, 7))))
    finally:
        directory.chmod(0o755)
    assert [p.name for p in directory.iterdir()] == ["tau_ilc.npy"]
    np.testing.assert_array_equal(memory.read_memory(path, 5), np.ones((5, 7)))


def test_a_write_failing_halfway_removes_its_temporary_file(lib, tmp_path):
    """A file size limit makes the write fail after the temporary file exists (a full disk, say)."""
    path = tmp_path / "tau_ilc.npy"
    memory.write_memory(path, np.ones((5, 7)))
    script = textwrap.dedent(f"""
        import ctypes, resource, signal, numpy as np
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (10000, 10000))
        lib = ctypes.CDLL({str(lib.path)!r})
        tau = np.zeros((1000, 7))
        msg = ctypes.create_string_buffer(512)
        r = lib.t_npy_write_memory({str(path).encode()!r}, tau.ctypes.data_as(ctypes.c_void_p),
                                   ctypes.c_size_t(1000), ctypes.c_size_t(7), msg, ctypes.c_size_t(512))
        print(r, msg.value.decode())
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=20)
    assert result.stdout.strip() == f"-1 {path}: cannot write the learning memory: File too large", result.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["tau_ilc.npy"]
    np.testing.assert_array_equal(memory.read_memory(path, 5), np.ones((5, 7)))


def test_read_regular_file_bounds(lib, tmp_path):
    path = tmp_path / "data.bin"
    path.write_bytes(b"abc\0def")
    data, size, not_found = ctypes.c_void_p(), ctypes.c_size_t(), ctypes.c_int(7)
    msg = ctypes.create_string_buffer(MSG_SIZE)
    assert lib.t_files_read_regular(str(path).encode(), 7, ctypes.byref(data), ctypes.byref(size),
                                    ctypes.byref(not_found), msg, MSG_SIZE) == 0
    assert ctypes.string_at(data, size.value + 1) == b"abc\0def\0" and not_found.value == 0
    lib.t_free(data)
    assert lib.t_files_read_regular(str(path).encode(), 6, ctypes.byref(data), ctypes.byref(size),
                                    ctypes.byref(not_found), msg, MSG_SIZE) == -1
    assert msg.value == b"7 bytes, larger than the 6 allowed" and not data
    assert lib.t_files_read_regular(str(tmp_path / "none").encode(), 6, ctypes.byref(data), ctypes.byref(size),
                                    ctypes.byref(not_found), msg, MSG_SIZE) == -1
    assert not_found.value == 1 and msg.value == b"No such file or directory"
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    assert lib.t_files_read_regular(str(empty).encode(), 0, ctypes.byref(data), ctypes.byref(size), None,
                                    msg, MSG_SIZE) == 0
    assert size.value == 0 and ctypes.string_at(data, 1) == b"\0"
    lib.t_free(data)


# ---- reference CSV (reference_csv.c) ----

@pytest.fixture(scope="session")
def ellipse_reference_csv(full_build):
    """The project's reference, as `ilc-fmi build` writes it."""
    return full_build["reference"]


def assert_same_reference(ours, theirs):
    for name in ("time", "q_d", "qd_d", "qdd_d"):
        assert same_bits(getattr(ours, name), getattr(theirs, name)), name


def test_reads_the_project_reference_bit_for_bit(lib, ellipse_reference_csv):
    ours, msg = c_read_reference(lib, ellipse_reference_csv)
    assert msg == ""
    assert len(ours) == 9665
    assert_same_reference(ours, read_reference(ellipse_reference_csv))


def _random_reference(rows, seed):
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.integers(-300, 300, size=(rows, 7))
    return Reference(np.arange(rows) * 1e-3, rng.normal(size=(rows, 7)) * scale, rng.normal(size=(rows, 7)),
                     rng.uniform(-1e-310, 1e-310, size=(rows, 7)))


def test_reads_random_17_digit_values_bit_for_bit(lib, tmp_path):
    path = tmp_path / "reference.csv"
    write_reference(path, _random_reference(500, 3))
    ours, msg = c_read_reference(lib, path)
    assert msg == ""
    assert_same_reference(ours, read_reference(path))


def _hand_written(line_end="\n", final=True):
    values = ["0.1", "1e-3", "-0", "  5.  ", "+.5E+2", "\t7", "1E5", "-2.5e-7", "3", "0.30000000000000004",
              "123456789012345678901234567890", "1e-320", "-.0", "8", "9.", "10", "11", "1.7976931348623157e308",
              "2.2250738585072014e-308", "4.9e-324", "0.5"]
    rows = [",".join(["0"] + values), ",".join(["0.25"] + values[::-1]), ",".join(["0.5"] + values)]
    return ",".join(columns(7)) + line_end + line_end.join(rows) + (line_end if final else "")


@pytest.mark.parametrize("line_end,final", [("\n", True), ("\r\n", True), ("\n", False), ("\r\n", False)])
def test_reads_hand_written_numbers_like_numpy(lib, tmp_path, line_end, final):
    path = tmp_path / "reference.csv"
    path.write_bytes(_hand_written(line_end, final).encode())
    ours, msg = c_read_reference(lib, path)
    assert msg == ""
    assert_same_reference(ours, read_reference(path))
    assert np.signbit(ours.q_d[0, 2]) and ours.dt == 0.25


COMMA_DECIMAL_LOCALES = [b"de_DE.UTF-8", b"de_DE.utf8", b"fr_FR.UTF-8", b"fr_FR.utf8", b"nl_NL.UTF-8", b"it_IT.UTF-8",
                         b"es_ES.UTF-8", b"ru_RU.UTF-8", b"de_DE"]


def _compiled_comma_locale(tmp_path, monkeypatch):
    """de_DE.UTF-8 compiled by glibc's localedef into tmp_path and found through LOCPATH (read by setlocale)."""
    localedef = shutil.which("localedef")
    if localedef is None:
        return False
    done = subprocess.run([localedef, "-i", "de_DE", "-f", "UTF-8", str(tmp_path / "de_DE.UTF-8")],
                          capture_output=True, timeout=60)
    if done.returncode != 0 or not (tmp_path / "de_DE.UTF-8").is_dir():
        return False
    monkeypatch.setenv("LOCPATH", str(tmp_path))
    return True


def test_numbers_do_not_depend_on_the_process_locale(lib, tmp_path, monkeypatch):
    libc = ctypes.CDLL(None)
    libc.setlocale.restype = ctypes.c_char_p
    libc.setlocale.argtypes = [ctypes.c_int, ctypes.c_char_p]
    lc_all = 6  # glibc
    previous = libc.setlocale(lc_all, None)
    path = tmp_path / "reference.csv"
    path.write_bytes(_hand_written().encode())
    expected = read_reference(path)
    try:
        for name in COMMA_DECIMAL_LOCALES:
            if libc.setlocale(lc_all, name) is not None:
                break
        else:
            if not _compiled_comma_locale(tmp_path, monkeypatch) or libc.setlocale(lc_all, b"de_DE.UTF-8") is None:
                pytest.skip("no comma-decimal locale installed, and localedef could not make one")
        buffer = ctypes.create_string_buffer(32)
        libc.snprintf(buffer, 32, b"%.1f", ctypes.c_double(0.5))
        assert buffer.value == b"0,5"  # the locale is in force for the C library
        ours, msg = c_read_reference(lib, path)
    finally:
        libc.setlocale(lc_all, previous)
    assert msg == ""
    assert_same_reference(ours, expected)


def _reference_text(rows=3):
    return _hand_written().splitlines()[: rows + 1]


BAD_REFERENCES = {
    "header": lambda: "time,q_d[1]\n0,1\n",
    "header with spaces": lambda: "time, " + ",".join(columns(7)[1:]) + "\n",
    "2 joints": lambda: ",".join(columns(2)) + "\n0,1,2,3,4,5,6\n0.1,1,2,3,4,5,6\n",
    "one row": lambda: "\n".join(_reference_text(1)) + "\n",
    "no rows": lambda: _reference_text(0)[0] + "\n",
    "no rows, comments": lambda: _reference_text(0)[0] + "\n# nothing\n\n",
    "21 columns": lambda: ",".join(columns(7)) + "\n" + "0" + ",1" * 20 + "\n0.1" + ",1" * 20 + "\n",
    "23 columns": lambda: ",".join(columns(7)) + "\n" + "0" + ",1" * 22 + "\n0.1" + ",1" * 22 + "\n",
    "columns change": lambda: "\n".join(_reference_text(2)) + "\n\n0.5" + ",1" * 20 + "\n",
    "not a number": lambda: "\n".join(_reference_text(2)).replace(",8,", ", x ,", 1) + "\n",
    "empty field": lambda: "\n".join(_reference_text(2)).replace(",8,", ",,", 1) + "\n",
    "hex": lambda: "\n".join(_reference_text(2)).replace(",8,", ",0x8,", 1) + "\n",
    "quoted": lambda: "\n".join(_reference_text(2)).replace(",8,", ",'8',", 1) + "\n",
    "nan": lambda: "\n".join(_reference_text(3)).replace(",8,", ",nan,", 3) + "\n",
    "inf": lambda: "\n".join(_reference_text(2) + [_reference_text(3)[3].replace(",1E5,", ",-Infinity,")]) + "\n",
    "overflow": lambda: "\n".join(_reference_text(3)).replace(",1E5,", ",1e400,") + "\n",
    "time from 1": lambda: "\n".join(_reference_text(3)).replace("\n0,", "\n1,", 1) + "\n",
    "time unequal": lambda: "\n".join(_reference_text(3)).replace("\n0.5,", "\n0.6,", 1) + "\n",
    "time backwards": lambda: "\n".join(_reference_text(3)).replace("\n0.25,", "\n-0.25,", 1) + "\n",
    "carriage return": lambda: "\n".join(_reference_text(3)).replace(",8,", ",8\r,", 1) + "\n",
    "blank line of spaces": lambda: "\n".join(_reference_text(2)) + "\n   \n",
}


@pytest.mark.parametrize("case", BAD_REFERENCES)
def test_bad_references_are_refused_with_python_s_message(lib, tmp_path, case):
    path = tmp_path / "reference.csv"
    path.write_bytes(BAD_REFERENCES[case]().encode())
    back, msg = c_read_reference(lib, path)
    assert back is None
    with pytest.warns(UserWarning) if case.startswith("no rows") else _no_warning():
        assert msg == python_message(read_reference, path, 7)


class _no_warning:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_unreadable_references_are_refused_with_python_s_message(lib, tmp_path):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    latin1 = tmp_path / "latin1.csv"
    latin1.write_bytes(",".join(columns(7)).encode() + b"\n# caf\xe9\n")
    cut = tmp_path / "cut.csv"
    cut.write_bytes(",".join(columns(7)).encode() + b"\n# caf\xc3")
    for path in (tmp_path / "missing.csv", fifo, Path("/dev/zero"), tmp_path, latin1, cut):
        back, msg = with_timeout(lambda path=path: c_read_reference(lib, path))
        assert back is None and msg == python_message(read_reference, path, 7)


# ---- Q-filter (q_filter.c) ----

def test_filter_design_is_scipy_s_butterworth(lib):
    exact = 0
    cutoffs = [0.5, 10.0, 100.0, 450.0, *np.geomspace(0.01, 0.499 / DT, 200)]
    for cutoff in cutoffs:
        b, a, zi = np.zeros(3), np.zeros(3), np.zeros(2)
        lib.t_q_filter_design(cutoff, DT, _ptr(b), _ptr(a), _ptr(zi))
        b_scipy, a_scipy = scipy.signal.butter(2, cutoff, fs=1.0 / DT)
        zi_scipy = scipy.signal.lfilter_zi(b_scipy, a_scipy)
        # Bit for bit on every numpy SIMD path and BLAS kernel tried (204 of 204); scipy builds b and a from the
        # poles through numpy's complex arithmetic and zi through LAPACK, which another build may round
        # otherwise by a few eps of these coefficients of order 1 (1e-14 = 45 eps)
        np.testing.assert_allclose(b, b_scipy, rtol=1e-14, atol=0)
        np.testing.assert_allclose(a, a_scipy, rtol=0, atol=1e-14)
        # (I - A) zi = B is ill-conditioned at low cutoffs: 1e-16 in a gives 1e-12 in zi
        np.testing.assert_allclose(zi, zi_scipy, rtol=1e-11, atol=0)
        exact += same_bits(np.r_[b, a, zi], np.r_[b_scipy, a_scipy, zi_scipy])
    print(f"butter/lfilter_zi: {exact} of {len(cutoffs)} cutoffs bit-identical to scipy's")


@pytest.mark.parametrize("n", [10, 11, 100, 9665])
@pytest.mark.parametrize("cutoff", [0.5, 10.0, 100.0, 450.0])
def test_q_filter_is_law_q_filter(lib, n, cutoff):
    x = np.random.default_rng(n).normal(scale=3.0, size=(n, 7)) + np.linspace(0.0, 5.0, n)[:, None]
    expected = law.q_filter(x, cutoff, DT)
    ours = x.copy()
    msg = ctypes.create_string_buffer(MSG_SIZE)
    assert lib.t_q_filter_apply(_ptr(ours), n, 7, cutoff, DT, msg, MSG_SIZE) == 0, msg.value
    error = np.max(np.abs(ours - expected)) / np.max(np.abs(x))
    print(f"q_filter n={n} cutoff={cutoff} Hz: max |C - scipy| / max |x| = {error:.2e}")
    # 0 on every numpy SIMD path and BLAS kernel tried: ours runs scipy's lfilter recursion in its order. The
    # tolerance leaves room for start states zi that another LAPACK rounds otherwise (1e-12 relative at the
    # lowest cutoff, above), which the filter scales by x[0] and lets decay.
    assert error <= 1e-12


def test_q_filter_refuses_short_signals_and_bad_cutoffs(lib):
    x = np.ones((9, 7))
    msg = ctypes.create_string_buffer(MSG_SIZE)
    assert lib.t_q_filter_apply(_ptr(x), 9, 7, 10.0, DT, msg, MSG_SIZE) == -1
    assert msg.value == b"the Q-filter needs more than 9 samples, got 9"
    with pytest.raises(ValueError):
        scipy.signal.filtfilt(*scipy.signal.butter(2, 10.0, fs=1 / DT), x, axis=0, padtype="even")
    x = np.ones((20, 7))
    for cutoff in (0.0, -1.0, 0.5 / DT, np.nan):
        assert lib.t_q_filter_apply(_ptr(x), 20, 7, cutoff, DT, msg, MSG_SIZE) == -1
        assert msg.value.startswith(b"the Q-filter needs 0 < cutoff < 0.5 / dt")
    assert np.all(x == 1.0)


# ---- resampling (resample.c) ----

def test_grid_count_is_len_of_resample_grid(lib):
    rng = np.random.default_rng(5)
    cases = [(9.8, 1e-3), (9.8, DT), (9.8, 5e-4), (9.8, 2e-3), (9.8, DT * 1.5), (0.3, 0.1), (1.0, 0.1), (0.0, 1e-3),
             (1e-3, 1e-3), (0.7, 0.1), (9.8, 0.7), (1.0, 1.0 / 3.0)]
    cases += [(k * h, h) for k in (1, 7, 100, 9664) for h in (1e-3, 0.1, DT, 1.0 / 3.0)]
    cases += [(k * h * (1.0 - f), h) for k in (10, 9664) for h in (1e-3, DT) for f in (0.9e-6 / k, 1.1e-6 / k)]
    cases += [(float(d), float(h)) for d, h in zip(rng.uniform(0, 20, 200), rng.uniform(1e-4, 0.05, 200))]
    cases += [(-1e-3, 1e-3), (-0.5, 1e-3), (-1e-10, 1e-3)]
    for duration, h in cases:
        assert lib.t_resample_grid_count(duration, h) == len(resample.grid(duration, h)), (duration, h)
    assert lib.t_resample_grid_count(1.0, 0.0) == 0 and lib.t_resample_grid_count(np.nan, 1e-3) == 0


def _hermite5_rounding_bound(dt, q, qd, qdd, time):
    """Per sample and derivative, 32 eps times S / dt^d, S the sum of the magnitudes of every term the
    interpolant adds up: |s^j basis[k, j]| |knot_k| over j and k. Each side rounds the powers of s (a few ulp:
    libm's pow, numpy's SIMD pow), the basis weights (six-term sums, with fused multiply-adds in the C code and
    in some BLAS kernels, without in others) and the sum over the knots to within some 16 eps of S. A weight
    near 0 is a difference of terms up to 15, so S, not |weight x knot|, bounds it. For qdd, S is some 4e9
    times |qdd| (q ~ 1 rad over dt^2 ~ 1e-6 s^2, weights of terms up to 180); measured against a BLAS kernel
    without fused multiply-adds (OPENBLAS_CORETYPE=Sandybridge): 1.4 eps S at most, qdd off by 5.1e-9."""
    n = len(q)
    x = np.clip(time / dt, 0.0, n - 1.0)
    i = np.minimum(np.floor(x).astype(int), n - 2)
    s = (x - i)[:, None]
    powers = s ** np.arange(6)
    d_powers = np.concatenate([np.zeros_like(s), powers[:, :5] * np.arange(1, 6)], axis=1)
    dd_powers = np.concatenate([np.zeros((len(s), 2)), powers[:, :4] * (np.arange(2, 6) * np.arange(1, 5))], axis=1)
    knots = [np.abs(k) for k in (q[i], dt * qd[i], dt**2 * qdd[i], q[i + 1], dt * qd[i + 1], dt**2 * qdd[i + 1])]
    terms = [np.abs(p) @ np.abs(resample._BASIS.T) for p in (powers, d_powers, dd_powers)]
    return [32 * np.finfo(float).eps * sum(t[:, k:k + 1] * knots[k] for k in range(6)) / dt**d
            for d, t in enumerate(terms)]


@pytest.mark.parametrize("h", [1e-3, 5e-4, 2e-3, DT * 1.5])
def test_hermite5_is_resample_hermite5(lib, ellipse_reference_csv, h):
    ref = read_reference(ellipse_reference_csv)
    duration = ref.time[-1]
    time_points = resample.grid(duration, h)
    m = len(time_points)
    assert lib.t_resample_grid_count(duration, h) == m
    expected = resample.hermite5(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d, time_points)
    bounds = _hermite5_rounding_bound(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d, time_points)
    outputs = [np.zeros((m, 7)) for _ in range(3)]
    inputs = [np.ascontiguousarray(a) for a in (ref.q_d, ref.qd_d, ref.qdd_d)]
    lib.t_resample_hermite5(ref.dt, len(ref), 7, *map(_ptr, inputs), h, m, *map(_ptr, outputs))
    for ours, theirs, bound, name in zip(outputs, expected, bounds, ("q_d", "qd_d", "qdd_d")):
        difference = np.abs(ours - theirs)
        ratio = np.max(np.divide(difference, bound, out=np.where(difference > 0, np.inf, 0.0), where=bound > 0))
        print(f"hermite5 h={h:.6g} {name}: max |C - numpy| / rounding bound = {ratio:.2e}")
        # 0 where numpy's BLAS fuses multiply-adds as the C code does; 5.1e-9 relative on qdd_d where it does
        # not (an AVX-512 CPU; OPENBLAS_CORETYPE=Sandybridge or Prescott here)
        assert ratio <= 1.0, name


BASELINE_HERMITE5 = """
import sys
import numpy as np
from ilc_fmi.fmu.controller import resample
from ilc_fmi.task.reference_file import read_reference
ref = read_reference(sys.argv[1])
np.savez(sys.argv[3], *resample.hermite5(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d,
                                          resample.grid(ref.time[-1], float(sys.argv[2]))))
"""


def test_hermite5_stays_within_its_bound_where_numpy_runs_its_baseline_paths(lib, ellipse_reference_csv, tmp_path):
    """The C code against numpy as another CPU runs it (tests/cpu_dispatch.py): a BLAS kernel without fused
    multiply-adds is what moved qdd_d by 5.1e-9 relative on an AVX-512 CPU."""
    h = 1e-3
    subprocess.run([sys.executable, "-c", BASELINE_HERMITE5, str(ellipse_reference_csv), repr(h),
                    str(tmp_path / "numpy.npz")], check=True, env=baseline_environment(), timeout=120)
    with np.load(tmp_path / "numpy.npz") as saved:
        expected = [saved[f"arr_{k}"] for k in range(3)]
    ref = read_reference(ellipse_reference_csv)
    time_points = resample.grid(ref.time[-1], h)
    outputs = [np.zeros((len(time_points), 7)) for _ in range(3)]
    inputs = [np.ascontiguousarray(a) for a in (ref.q_d, ref.qd_d, ref.qdd_d)]
    lib.t_resample_hermite5(ref.dt, len(ref), 7, *map(_ptr, inputs), h, len(time_points), *map(_ptr, outputs))
    bounds = _hermite5_rounding_bound(ref.dt, ref.q_d, ref.qd_d, ref.qdd_d, time_points)
    for ours, theirs, bound, name in zip(outputs, expected, bounds, ("q_d", "qd_d", "qdd_d")):
        assert np.all(np.abs(ours - theirs) <= bound), name


# ---- other platforms ----

@pytest.mark.parametrize("target", ["windows-x86_64", "macos-aarch64", "macos-x86_64"])
def test_compiles_warning_free_for_other_platforms(tmp_path, target):
    if not toolchain.available(target):
        pytest.skip(f"no compiler for {target} (pip install ziglang)")
    sources = _copy_sources(tmp_path / "src")
    output = tmp_path / f"controller{toolchain.TARGETS[target].suffix}"
    toolchain.compile_library(target, sources, LIBRARY_FILES, output)
    assert output.stat().st_size > 0


def test_concurrent_writers_and_readers_share_no_state(lib, tmp_path):
    """ctypes releases the GIL: threads write one memory and read it back at once, as FMU instances may."""
    path = tmp_path / "tau_ilc.npy"
    memory.write_memory(path, np.zeros((50, 7)))
    failures = []

    def work(seed):
        for k in range(20):
            value = float(seed * 100 + k)
            result, msg = c_write_memory(lib, path, np.full((50, 7), value))
            back, read_msg = c_read_memory(lib, path, 50)
            if result != 0 or back is None or np.unique(back).size != 1:
                failures.append((msg, read_msg))

    threads = [threading.Thread(target=work, args=(seed,)) for seed in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(30)
    assert not failures
    assert [p.name for p in tmp_path.iterdir()] == ["tau_ilc.npy"]


def test_hermite5_clamps_times_beyond_the_reference_and_holds_a_single_sample(lib):
    rng = np.random.default_rng(11)
    q, qd, qdd = (np.ascontiguousarray(rng.normal(size=(50, 3))) for _ in range(3))
    dt, h, m = 0.01, 0.0137, 45  # the last points lie beyond t = 0.49
    expected = resample.hermite5(dt, q, qd, qdd, np.arange(m) * h)
    outputs = [np.zeros((m, 3)) for _ in range(3)]
    lib.t_resample_hermite5(dt, 50, 3, _ptr(q), _ptr(qd), _ptr(qdd), h, m, *map(_ptr, outputs))
    for ours, theirs, bound in zip(outputs, expected, _hermite5_rounding_bound(dt, q, qd, qdd, np.arange(m) * h)):
        assert np.all(np.abs(ours - theirs) <= bound)
    lib.t_resample_hermite5(dt, 1, 3, _ptr(q), _ptr(qd), _ptr(qdd), h, m, *map(_ptr, outputs))
    for ours, held in zip(outputs, (q, qd, qdd)):
        assert np.all(ours == held[0])


# ---- the Windows branches, run under Wine ----

WINDOWS_PROGRAM_C = textwrap.dedent(r"""
    #include <locale.h>
    #include <stdio.h>
    #include <stdlib.h>
    #include <string.h>
    #include "npy.h"
    #include "q_filter.h"
    #include "reference_csv.h"
    #include "resample.h"

    static void report(const char *what, int result, const char *msg) { printf("%s %d %s\n", what, result, msg); }

    int main(int argc, char **argv)
    {
        Reference ref;
        char msg[512];
        double *back = NULL, *filtered, *out[3];
        size_t rows = 0, m, k;
        int result;
        double h = argc > 1 ? atof(argv[1]) : 0.0; /* before the comma-decimal locale below */
        const char *locale = setlocale(LC_ALL, "de-DE");
        const struct lconv *conventions = localeconv();
        printf("decimal point %s\n", locale != NULL ? conventions->decimal_point : "none");
        result = reference_read("reference.csv", 7, &ref, msg, sizeof msg);
        report("reference", result, msg);
        if (result != 0)
            return 1;
        report("q_d", npy_write_memory("q_d.npy", ref.q_d, ref.n, 7, msg, sizeof msg), msg);
        report("qd_d", npy_write_memory("qd_d.npy", ref.qd_d, ref.n, 7, msg, sizeof msg), msg);
        report("qdd_d", npy_write_memory("qdd_d.npy", ref.qdd_d, ref.n, 7, msg, sizeof msg), msg);
        filtered = (double *)malloc(ref.n * 7 * sizeof(double));
        memcpy(filtered, ref.q_d, ref.n * 7 * sizeof(double));
        report("filter", q_filter_apply(filtered, ref.n, 7, 10.0, ref.dt, msg, sizeof msg), msg);
        report("filtered", npy_write_memory("filtered.npy", filtered, ref.n, 7, msg, sizeof msg), msg);
        m = resample_grid_count(ref.time[ref.n - 1], h);
        for (k = 0; k < 3; k++)
            out[k] = (double *)malloc(m * 7 * sizeof(double));
        resample_hermite5(ref.dt, ref.n, 7, ref.q_d, ref.qd_d, ref.qdd_d, h, m, out[0], out[1], out[2]);
        report("resampled", npy_write_memory("resampled.npy", out[1], m, 7, msg, sizeof msg), msg);
        /* a non-ASCII name, written twice (the second replaces the first), read back */
        report("write", npy_write_memory("t\xc3\xbc.npy", filtered, 3, 7, msg, sizeof msg), msg);
        report("replace", npy_write_memory("t\xc3\xbc.npy", ref.q_d, 5, 7, msg, sizeof msg), msg);
        result = npy_read_memory("t\xc3\xbc.npy", 7, 10, &back, &rows, msg, sizeof msg);
        printf("read %d %s %d\n", result, msg, (int)rows);
        if (result == 0)
            report("same", memcmp(back, ref.q_d, 5 * 7 * sizeof(double)), "");
        free(back);
        reference_free(&ref);
        /* numbers from 1e-310 to 1e300: the C library's strtod must round them all correctly */
        result = reference_read("extreme.csv", 7, &ref, msg, sizeof msg);
        report("extreme", result, msg);
        if (result == 0) {
            report("extreme q_d", npy_write_memory("extreme_q_d.npy", ref.q_d, ref.n, 7, msg, sizeof msg), msg);
            report("extreme qdd_d", npy_write_memory("extreme_qdd_d.npy", ref.qdd_d, ref.n, 7, msg, sizeof msg), msg);
        }
        report("device", npy_write_memory("NUL", filtered, 3, 7, msg, sizeof msg), msg);
        report("missing", npy_read_memory("missing.npy", 7, 10, &back, &rows, msg, sizeof msg), msg);
        report("no folder", npy_write_memory("missing\\t.npy", filtered, 3, 7, msg, sizeof msg), msg);
        reference_free(&ref);
        free(filtered);
        for (k = 0; k < 3; k++)
            free(out[k]);
        return 0;
    }
""")


def test_windows_build_runs_under_wine(tmp_path):
    from fmi_hosts import wine

    command, why = wine()
    if command is None:
        pytest.skip(why)
    if not toolchain.available("windows-x86_64"):
        pytest.skip("no compiler for windows-x86_64 (pip install ziglang)")
    sources = _copy_sources(tmp_path / "src")
    (sources / "main.c").write_text(WINDOWS_PROGRAM_C)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    program = run_dir / "native_test.exe"
    subprocess.run([sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-windows-gnu", *toolchain.CFLAGS,
                    "-g0", "-s", "-I.", "main.c", *LIBRARY_FILES, "-o", str(program)],
                   cwd=sources, check=True, capture_output=True)
    rng = np.random.default_rng(9)
    reference = Reference(np.arange(300) * DT, *(rng.normal(size=(300, 7)) for _ in range(3)))
    write_reference(run_dir / "reference.csv", reference)
    write_reference(run_dir / "extreme.csv", _random_reference(300, 10))
    h = DT * 0.7
    result = subprocess.run([*command, program.name, repr(h)], cwd=run_dir, capture_output=True, text=True,
                            timeout=60, env=dict(os.environ, WINEDEBUG="-all"))
    lines = result.stdout.splitlines()
    assert result.returncode == 0, result.stdout + result.stderr
    expected = read_reference(run_dir / "reference.csv")
    for name in ("q_d", "qd_d", "qdd_d"):  # Windows' strtod and Python's both round correctly: bit for bit
        assert same_bits(np.load(run_dir / f"{name}.npy"), getattr(expected, name)), name
    extreme = read_reference(run_dir / "extreme.csv")
    assert same_bits(np.load(run_dir / "extreme_q_d.npy"), extreme.q_d)
    assert same_bits(np.load(run_dir / "extreme_qdd_d.npy"), extreme.qdd_d)
    ours = np.load(run_dir / "filtered.npy")
    theirs = law.q_filter(expected.q_d, 10.0, expected.dt)
    error = np.max(np.abs(ours - theirs)) / np.max(np.abs(expected.q_d))
    print(f"Windows q_filter: max |C - scipy| / max |x| = {error:.2e}")
    assert error <= 1e-12  # as test_q_filter_is_law_q_filter
    ours = np.load(run_dir / "resampled.npy")
    grid = resample.grid(expected.time[-1], h)
    theirs = resample.hermite5(expected.dt, expected.q_d, expected.qd_d, expected.qdd_d, grid)[1]
    bound = _hermite5_rounding_bound(expected.dt, expected.q_d, expected.qd_d, expected.qdd_d, grid)[1]
    assert ours.shape == theirs.shape
    ratio = np.max(np.abs(ours - theirs) / bound)
    print(f"Windows hermite5 qd_d: max |C - numpy| / rounding bound = {ratio:.2e}")
    assert ratio <= 1.0  # as test_hermite5_is_resample_hermite5
    assert "read 0  5" in lines and "same 0 " in lines
    assert "device -1 NUL: cannot write the learning memory: is a character device, not a regular file: not " \
           "replaced" in lines
    assert "missing -1 missing.npy: learning memory not found" in lines
    assert any(line.startswith("no folder -1 missing\\t.npy: cannot write the learning memory: ") for line in lines)
    assert sorted(p.name for p in run_dir.iterdir()) == sorted(
        ["native_test.exe", "reference.csv", "extreme.csv", "extreme_q_d.npy", "extreme_qdd_d.npy", "q_d.npy",
         "qd_d.npy", "qdd_d.npy", "filtered.npy", "resampled.npy", "tü.npy"])


# ---- any number of joints: the readers take it as an argument, the law (law.c) at compile time ----

@pytest.mark.parametrize("n_joints", [1, 2, 12])
def test_memories_of_any_number_of_joints_are_numpy_s(lib, tmp_path, n_joints):
    tau_ilc = np.random.default_rng(n_joints).normal(scale=10.0, size=(50, n_joints))
    expected = io.BytesIO()
    np.save(expected, tau_ilc, allow_pickle=False)
    path = tmp_path / "tau_ilc.npy"
    assert c_write_memory(lib, path, tau_ilc) == (0, "")
    assert path.read_bytes() == expected.getvalue()
    back, msg = c_read_memory(lib, path, 50, n_joints)
    assert msg == "" and same_bits(back, tau_ilc)
    for other in (7, n_joints + 1):
        back, msg = c_read_memory(lib, path, 50, other)
        assert back is None and msg == python_message(memory.read_memory, str(path), 50, other)
        assert msg == f"{path}: learning memory has {n_joints} joint columns, expected {other}"


@pytest.mark.parametrize("n_joints", [1, 2, 12])
def test_references_of_any_number_of_joints_are_read_as_python_reads_them(lib, tmp_path, n_joints):
    path = tmp_path / "reference.csv"
    rng = np.random.default_rng(n_joints)
    write_reference(path, Reference(np.arange(300) * DT, *(rng.normal(size=(300, n_joints)) for _ in range(3))))
    ours, msg = c_read_reference(lib, path, n_joints)
    assert msg == ""
    theirs = read_reference(path)
    for name in ("time", "q_d", "qd_d", "qdd_d"):
        assert same_bits(getattr(ours, name), getattr(theirs, name)), name
    back, msg = c_read_reference(lib, path, 7 if n_joints != 7 else 2)
    assert back is None and msg == python_message(read_reference, path, 7 if n_joints != 7 else 2)
    assert msg == f"{path}: reference has {n_joints} joints, expected {7 if n_joints != 7 else 2}"
    # the header of n joints over rows of one value less
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0]] + [line.rsplit(",", 1)[0] for line in lines[1:]]) + "\n")
    back, msg = c_read_reference(lib, path, n_joints)
    assert back is None and msg == python_message(read_reference, path, n_joints)
    assert msg == f"{path}: expected at least 2 rows of {1 + 3 * n_joints} values, got (300, {3 * n_joints})"


LAW_EXPORTS_C = textwrap.dedent("""
    #include "law.h"
    #define EXPORT __attribute__((visibility("default")))
    EXPORT size_t t_n_joints(void) { return N_JOINTS; }
    EXPORT size_t t_gains_size(void) { return sizeof(Gains); }
    /* One trial: every sample from the measurement (q, qd), then the next tau_ilc; all arrays n x N_JOINTS. */
    EXPORT int t_law_trial(const Gains *g, size_t n, double dt, const double *q_d, const double *qd_d,
                           const double *tau_id, const double *tau_ilc, const double *q, const double *qd, double *e,
                           double *tau_fb, double *tau, double *next, char *msg, size_t msg_size)
    {
        Trial t;
        double used_tau_id[N_JOINTS], used_tau_ilc[N_JOINTS];
        size_t k;
        int result;
        if (law_check_gains(g, msg, msg_size) || law_trial_init(&t, n, dt, q_d, qd_d, tau_id, tau_ilc, g, msg,
                                                                   msg_size))
            return -1;
        for (k = 0; k < n; k++) {
            const size_t at = k * N_JOINTS;
            law_sample(&t, g, k, q + at, qd + at, e + at, tau_fb + at, tau + at, used_tau_id, used_tau_ilc);
        }
        result = law_next_tau_ilc(&t, g, next, msg, msg_size);
        law_trial_free(&t);
        return result;
    }
""")


def _c_gains(n_joints):
    vector = ctypes.c_double * n_joints

    class CGains(ctypes.Structure):
        _fields_ = [("Kp", vector), ("Kd", vector), ("gamma", ctypes.c_double), ("gamma_weight", vector),
                    ("saturation", ctypes.c_int), ("tau_max", vector), ("q_filter_cutoff", ctypes.c_double),
                    ("learning_shift", ctypes.c_int)]

    return CGains


@pytest.fixture(scope="module", params=[1, 2, 7, 12])
def law_lib(request, tmp_path_factory):
    """law.c and q_filter.c compiled for an arm of request.param joints, N_JOINTS from a variables.h as the
    FMU build generates it."""
    if not toolchain.available("linux-x86_64"):
        pytest.skip("builds and loads a Linux x86-64 library")
    n_joints = request.param
    sources = tmp_path_factory.mktemp(f"law_{n_joints}_sources")
    for name in ("law.c", "law.h", "q_filter.c", "q_filter.h"):
        shutil.copy(CONTROLLER_SOURCES / name, sources / name)
    shutil.copy(ROOT / "fmu_src" / "common" / "internal_names.h", sources / "internal_names.h")
    (sources / "variables.h").write_text(f"#define N_JOINTS {n_joints}\n")
    (sources / "exports.c").write_text(LAW_EXPORTS_C)
    output = tmp_path_factory.mktemp(f"law_{n_joints}") / "liblaw_test.so"
    toolchain.compile_library("linux-x86_64", sources, ["exports.c", "law.c", "q_filter.c"], output)
    library = ctypes.CDLL(str(output))
    library.t_n_joints.restype = library.t_gains_size.restype = ctypes.c_size_t
    library.t_law_trial.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, *[c_double_p] * 10,
                                    ctypes.c_char_p, ctypes.c_size_t]
    library.t_law_trial.restype = ctypes.c_int
    assert library.t_n_joints() == n_joints
    assert library.t_gains_size() == ctypes.sizeof(_c_gains(n_joints))
    return library, n_joints


def _c_law_trial(law_lib, gains, dt, q_d, qd_d, tau_id, tau_ilc, q, qd):
    library, n_joints = law_lib
    c_gains = _c_gains(n_joints)(
        tuple(gains.Kp), tuple(gains.Kd), gains.gamma, tuple(gains.gamma_weight), gains.tau_max is not None,
        tuple(gains.tau_ilc_max), gains.q_filter_cutoff, gains.learning_shift)
    inputs = [np.ascontiguousarray(a, dtype=float) for a in (q_d, qd_d, tau_id, tau_ilc, q, qd)]
    outputs = [np.zeros_like(q_d) for _ in range(4)]
    msg = ctypes.create_string_buffer(MSG_SIZE)
    result = library.t_law_trial(ctypes.byref(c_gains), len(q_d), dt, *map(_ptr, inputs), *map(_ptr, outputs),
                                 msg, MSG_SIZE)
    return result, msg.value.decode(), outputs


@pytest.mark.parametrize("cutoff", [0.0, 20.0])
@pytest.mark.parametrize("saturation", [False, True])
def test_law_of_any_number_of_joints_is_the_numpy_law(law_lib, cutoff, saturation):
    _, n_joints = law_lib
    rng = np.random.default_rng(100 * n_joints + 10 * saturation + int(cutoff))
    n = 500
    q_d, qd_d = rng.normal(size=(n, n_joints)), rng.normal(size=(n, n_joints))
    tau_id, tau_ilc = rng.normal(scale=5.0, size=(n, n_joints)), rng.normal(size=(n, n_joints))
    q, qd = q_d + rng.normal(scale=0.05, size=(n, n_joints)), qd_d + rng.normal(scale=0.5, size=(n, n_joints))
    tau_max = rng.uniform(6.0, 12.0, n_joints)
    gains = law.Gains(Kp=rng.uniform(10, 400, n_joints), Kd=rng.uniform(1, 40, n_joints), gamma=0.5,
                      gamma_weight=rng.uniform(0, 1, n_joints), tau_max=tau_max if saturation else None,
                      q_filter_cutoff=cutoff, learning_shift=2, tau_ilc_max=tau_max)
    result, msg, (e, tau_fb, tau, next_tau_ilc) = _c_law_trial(law_lib, gains, DT, q_d, qd_d, tau_id, tau_ilc, q,
                                                                qd)
    assert (result, msg) == (0, "")
    trial = law.Trial(q_d, qd_d, tau_id, tau_ilc, gains, DT)
    samples = [trial.sample(k, q[k], qd[k]) for k in range(n)]
    # e, Kp e + Kd de, tau_ilc + tau_id + tau_fb and its clipping: IEEE operations in the same order on
    # both sides, so bit for bit on any CPU (see same_bits)
    for name, ours in (("e", e), ("tau_fb", tau_fb), ("tau", tau)):
        assert same_bits(ours, np.array([getattr(s, name) for s in samples])), name
    assert not saturation or trial.saturated.any()
    expected = trial.next_tau_ilc()
    error = np.max(np.abs(next_tau_ilc - expected))
    print(f"law, {n_joints} joints, cutoff {cutoff} Hz, saturation {saturation}: max |C - numpy| tau_ilc' = "
          f"{error:.1e} N.m")
    assert error <= 1e-12  # the Q-filter's two recursions, as test_q_filter_is_law_q_filter: |x| ~ 10 N.m
    if cutoff == 0.0:
        assert same_bits(next_tau_ilc, expected)  # tau_ilc + gamma tau_fb, shifted and clipped: exact


def test_law_refuses_bad_gains_of_the_last_joint_with_python_s_message(law_lib):
    _, n_joints = law_lib
    kp = np.ones(n_joints)
    kp[-1] = -1.0
    bad = law.Gains(Kp=np.ones(n_joints), Kd=np.ones(n_joints), gamma=0.5, tau_ilc_max=np.ones(n_joints))
    object.__setattr__(bad, "Kp", kp)  # past the Python check, to reach the C one
    zeros = np.zeros((20, n_joints))
    result, msg, _ = _c_law_trial(law_lib, bad, DT, *[zeros] * 6)
    with pytest.raises(ValueError) as error:
        law.Gains(Kp=kp, Kd=np.ones(n_joints), gamma=0.5)
    assert result == -1 and msg == str(error.value) == f"Kp[{n_joints}] = -1.0 must be finite and non-negative"


def test_readers_refuse_to_be_asked_for_no_joints(lib, tmp_path):
    path = _save(tmp_path / "tau_ilc.npy", np.zeros((5, 7)))
    assert c_read_memory(lib, path, 5, 0) == (None, f"{path}: cannot read the learning memory of 0 joints")
    path = tmp_path / "reference.csv"
    path.write_text(_hand_written())
    assert c_read_reference(lib, path, 0) == (None, f"{path}: cannot read the reference of 0 joints")
