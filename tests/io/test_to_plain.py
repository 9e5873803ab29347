"""io.write.to_plain: the one numpy → plain Python conversion for JSON/TOML outputs."""

import json
import math
from pathlib import Path

import numpy as np

from isocorrect.io.write import to_plain


def test_numpy_paths_and_tuples_become_plain():
    doc = {"a": np.float64(1.5), "b": np.arange(3), "c": (np.int32(2), Path("x/y")),
           "d": {"e": np.float32(0.25)}}
    out = to_plain(doc)
    assert out == {"a": 1.5, "b": [0, 1, 2], "c": [2, "x/y"], "d": {"e": 0.25}}
    assert json.loads(json.dumps(out)) == out  # nothing numpy left


def test_options():
    assert to_plain({"a": None, "b": [None, 1]}, drop_none=True) == {"b": [None, 1]}
    assert list(to_plain({"b": 1, "a": {"d": 2, "c": 3}}, sort_keys=True)) == ["a", "b"]
    assert list(to_plain({"b": 1, "a": {"d": 2, "c": 3}}, sort_keys=True)["a"]) == ["c", "d"]
    out = to_plain({"x": [math.nan, np.float32(np.inf), 1.0]}, nan_to_none=True)
    assert out == {"x": [None, None, 1.0]}
    assert math.isnan(to_plain(math.nan))  # kept unless asked
