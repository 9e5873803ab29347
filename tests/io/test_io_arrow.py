"""numpy ↔ pyarrow conversion through buffers: same values as pyarrow's own path, and no
pandas import (it costs about 0.2 s of every apply)."""

import subprocess
import sys

import numpy as np
import pyarrow as pa
import pytest

from isocorrect.io.arrow import from_numpy, to_numpy

RNG = np.random.default_rng(3)
CASES = [
    RNG.normal(size=1000),
    RNG.integers(-5, 5, 1000),
    RNG.integers(0, 2, 1000).astype(np.int8),
    RNG.random(1000) > 0.5,
    np.array(["con", "ecc", "iso", "passive", "rest", "return", ""])[RNG.integers(0, 7, 9000)],
    np.array([f"label {i}" for i in RNG.integers(0, 400, 3000)]),  # many labels
    np.array(["späť", "ωα", "x"] * 5),
    np.zeros(0),
]


@pytest.mark.parametrize("values", CASES, ids=range(len(CASES)))
def test_from_numpy_equals_pyarrow(values):
    ours = from_numpy(values)
    ref = pa.array(values.astype(np.int64) if values.dtype.kind == "b" else values)
    assert ours.to_pylist() == ref.to_pylist()


@pytest.mark.parametrize("values", CASES[:3], ids=range(3))
def test_to_numpy_round_trip_over_chunks_and_slices(values):
    arr = from_numpy(values)
    chunked = pa.chunked_array([arr.slice(0, 10), arr.slice(10)])
    assert np.array_equal(to_numpy(chunked), values)
    assert np.array_equal(to_numpy(arr.slice(7, 20)), values[7:27])


def test_dictionary_text_to_numpy():
    col = pa.chunked_array([pa.array(["con", "ecc", "con"]).dictionary_encode(),
                            pa.array(["rest"]).dictionary_encode()])
    assert to_numpy(col).tolist() == ["con", "ecc", "con", "rest"]


def test_no_pandas_import():
    code = ("import sys, numpy as np; from isocorrect.io.arrow import from_numpy, to_numpy; "
            "a = from_numpy(np.arange(5.0)); b = from_numpy(np.array(['x', 'y'])); "
            "to_numpy(a); print('pandas' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.stdout.strip() == "False", res.stderr
