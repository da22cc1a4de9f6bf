"""The archive unpickler admits only array *reconstruction from bytes in the pickle*, bounded in
total: the memory bomb and uninitialised-memory pickles of issue 13 are refused in one line."""

from __future__ import annotations

import pickle
import resource
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conbots_cli.data import sax
from conbots_cli.data.sax import load_archive_expert_dataset, restricted_loads
from conbots_cli.errors import ConbotsError
from test_sax import _stand_in_pickle, demo_state, write_archive

MULTIARRAY = sax._numpy_multiarray()


class Reduced:
    """Pickles as ``fn(*args)`` (then ``BUILD state`` if given), like a hand-crafted pickle."""

    def __init__(self, fn: Any, args: tuple[Any, ...], state: Any = None) -> None:
        self.fn, self.args, self.state = fn, args, state

    def __reduce__(self) -> tuple[Any, ...]:
        return (self.fn, self.args) if self.state is None else (self.fn, self.args, self.state)


def with_observations(value: Any) -> bytes:
    state = demo_state()
    state["observations"] = value
    return _stand_in_pickle(state)


def test_ndarray_called_with_a_shape_is_refused_before_any_memory_is_taken(tmp_path: Path):
    bomb = with_observations(Reduced(np.ndarray, ((5_000_000, 6),)))
    assert len(bomb) < 1000
    path = write_archive(tmp_path / "HH_teacher.zip", bomb)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(ConbotsError, match=r"pickle calls numpy.ndarray\(\(5000000, 6\)\) itself \(uninitialised memory\), refused") as error:
        load_archive_expert_dataset(path)
    assert "\n" not in str(error.value)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak < 100_000, "no 240 MB array was built"


def test_reconstruct_of_a_large_empty_array_is_refused():
    bomb = Reduced(MULTIARRAY._reconstruct, (np.ndarray, (10**9,), b"b"))
    with pytest.raises(ConbotsError, match=r"calls _reconstruct\(.*\(1000000000,\)\).*refused"):
        restricted_loads(pickle.dumps(bomb, protocol=4), "x.zip")


def test_bytes_of_the_wrong_length_and_object_dtypes_are_refused():
    short = Reduced(MULTIARRAY._reconstruct, (np.ndarray, (0,), b"b"), (1, (1000, 6), np.dtype("f8"), False, b"\0" * 8))
    with pytest.raises(ConbotsError, match="fills an array of 48000 bytes from bytes data of another length"):
        restricted_loads(pickle.dumps(short, protocol=4), "x.zip")
    with pytest.raises(ConbotsError, match="dtype.*expected bool, integer or float"):
        restricted_loads(pickle.dumps(np.array([1, "a"], dtype=object), protocol=4), "x.zip")


def test_shared_bytes_cannot_amplify_past_the_bound(monkeypatch: pytest.MonkeyPatch):
    payload = b"\0" * 8000  # 1000 float64, pickled once and referenced 20 times
    arrays = [Reduced(MULTIARRAY._reconstruct, (np.ndarray, (0,), b"b"), (1, (1000,), np.dtype("f8"), False, payload)) for _ in range(20)]
    data = pickle.dumps(arrays, protocol=4)
    assert len(data) < 10_000
    assert len(restricted_loads(data, "x.zip")) == 20, "20 x 8 kB is within the default bound"
    monkeypatch.setattr(sax, "MAX_ARRAY_BYTES", 100_000)
    with pytest.raises(ConbotsError, match="builds more than 100000 bytes of arrays, refused"):
        restricted_loads(data, "x.zip")


@pytest.mark.parametrize("protocol", [3, 4])
def test_ordinary_array_pickles_still_load(protocol: int):
    arrays = {"f": np.arange(12.0).reshape(3, 4), "b": np.array([True, False]), "i": np.arange(3, dtype=np.int32),
              "s": np.float64(0.5), "fortran": np.asfortranarray(np.ones((2, 3)))}
    loaded = restricted_loads(pickle.dumps(arrays, protocol=protocol), "x.zip")
    for key, value in arrays.items():
        np.testing.assert_array_equal(loaded[key], value)
