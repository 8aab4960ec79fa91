"""The learning memory file: round trip, atomic write, and one-line errors for bad files."""

import numpy as np
import pytest

from ilc_fmi.fmu.controller import memory
from ilc_fmi.fmu.controller.memory import LearningMemoryError, read_memory, write_memory


def test_round_trip_is_bit_exact(tmp_path):
    tau_ilc = np.random.default_rng(1).normal(size=(50, 7))
    path = tmp_path / "tau_ilc.npy"
    write_memory(path, tau_ilc)
    back = read_memory(path, 50)
    assert back.dtype == np.float64 and back.tobytes() == tau_ilc.tobytes()
    np.testing.assert_array_equal(np.load(path), tau_ilc)  # plain numpy reads it
    assert [p.name for p in tmp_path.iterdir()] == ["tau_ilc.npy"]


def test_interrupted_write_keeps_the_old_memory(tmp_path, monkeypatch):
    path = tmp_path / "tau_ilc.npy"
    old = np.ones((40, 7))
    write_memory(path, old)

    real_save = np.save

    def save_half_then_die(f, array, **kwargs):
        real_save(f, array[: len(array) // 2], **kwargs)  # a partial file on disk ...
        raise KeyboardInterrupt  # ... and the trial is interrupted

    monkeypatch.setattr(memory.np, "save", save_half_then_die)
    with pytest.raises(KeyboardInterrupt):
        write_memory(path, np.full((40, 7), 2.0))
    monkeypatch.undo()
    np.testing.assert_array_equal(read_memory(path, 40), old)
    assert [p.name for p in tmp_path.iterdir()] == ["tau_ilc.npy"]  # no temporary file left


def test_write_into_a_missing_folder_is_a_one_line_error(tmp_path):
    path = tmp_path / "missing" / "tau_ilc.npy"
    with pytest.raises(LearningMemoryError, match="cannot write the learning memory") as err:
        write_memory(path, np.zeros((3, 7)))
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def _save(path, array):
    np.save(path, array)
    return path


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: d / "none.npy", "learning memory not found"),
        (lambda d: _save(d / "m.npy", np.zeros((10, 6))), "has 6 joint columns, expected 7"),
        (lambda d: _save(d / "m.npy", np.zeros((9, 7))), "has 9 samples, the reference has 10"),
        (lambda d: _save(d / "m.npy", np.zeros(70)), r"must be 2-D \(N, 7\), got shape \(70,\)"),
        (lambda d: _save(d / "m.npy", np.zeros((10, 7), np.float32)), "must be float64, got float32"),
        (lambda d: _save(d / "m.npy", np.where(np.eye(10, 7) > 0, np.nan, 0.0)), "non-finite value nan at sample 0"),
        (lambda d: _save(d / "m.npy", np.full((10, 7), np.inf)), "non-finite value inf"),
        (lambda d: (d / "m.npy").write_text("time,tau\n0,1\n") and d / "m.npy", "not a NumPy .npy learning memory"),
        # refused from its header, before anything is unpickled
        (lambda d: _save(d / "m.npy", np.array([{"a": 1}], dtype=object)), "must be float64, got object"),
    ],
)
def test_bad_memory_files_give_one_line_errors(tmp_path, make, message):
    path = make(tmp_path)
    with pytest.raises(LearningMemoryError, match=message) as err:
        read_memory(path, 10)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and "\n" not in text


@pytest.mark.parametrize("n_joints", [1, 2, 12])
def test_memories_of_any_number_of_joints(tmp_path, n_joints):
    path = tmp_path / "tau_ilc.npy"
    tau_ilc = np.random.default_rng(n_joints).normal(size=(10, n_joints))
    write_memory(path, tau_ilc)
    assert np.array_equal(read_memory(path, 10, n_joints), tau_ilc)
    other = 7 if n_joints != 7 else 2
    with pytest.raises(LearningMemoryError) as err:
        read_memory(path, 10, other)
    assert str(err.value) == f"{path}: learning memory has {n_joints} joint columns, expected {other}"
