"""The fast robust statistics (isocorrect.signal.stats) are numpy's, to the last bit.

``median`` against ``numpy.median`` on generated series (odd and even lengths, ties, signed
zeros, integers, single precision, NaN, empty); ``robust_sd`` against 1.4826 × the median
absolute deviation computed with numpy; ``piece_medians`` and ``centred_pieces`` against
the same taken piece by piece, through both of their paths (a few long pieces, many short
ones); and the robust SD of a normal sample is its SD.
"""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect.signal.stats import centred_pieces, median, piece_medians, robust_sd


def _same(a, b) -> bool:
    """Equal to the bit (NaN equal to NaN, and 0.0 not equal to -0.0)."""
    a, b = np.float64(a), np.float64(b)
    return a.tobytes() == b.tobytes() or (np.isnan(a) and np.isnan(b))


def _series(seed: int, n: int, kind: str) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n) * 10.0 ** float(rng.integers(-3, 4))
    if kind == "ties":
        x = np.round(x, 1)
    elif kind == "zeros":
        x = rng.choice([-0.0, 0.0, 1.0, -1.0], n)
    elif kind == "integers":
        return rng.integers(-5, 5, n)
    elif kind == "float32":
        return x.astype(np.float32)
    elif kind == "nan" and n:
        x[rng.integers(0, n)] = np.nan
    return x


KINDS = st.sampled_from(["plain", "ties", "zeros", "integers", "float32", "nan"])


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(0, 300), kind=KINDS)
def test_median_and_robust_sd_are_numpys(seed, n, kind):
    x = _series(seed, n, kind)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy warns on an empty series
        want = np.median(x)
        want_sd = 1.4826 * float(np.median(np.abs(x - want)))
    assert _same(median(x), want)
    assert _same(robust_sd(x), want_sd)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 10**6),
       lengths=st.lists(st.integers(1, 400), min_size=1, max_size=40),
       kind=st.sampled_from(["plain", "ties", "zeros"]))
def test_pieces_at_once_are_the_pieces_one_by_one(seed, lengths, kind):
    pieces = [_series(seed + i, n, kind).astype(float) for i, n in enumerate(lengths)]
    meds = piece_medians(np.concatenate(pieces), np.array(lengths))
    centred, sd = centred_pieces(pieces)
    for p, m, c, s in zip(pieces, meds, centred, sd):
        assert _same(m, np.median(p))
        want = p - np.median(p)
        assert c.tobytes() == want.tobytes()
        assert _same(s, 1.4826 * float(np.median(np.abs(want - np.median(want)))))


def test_the_robust_sd_of_a_normal_sample_is_its_sd():
    x = np.random.default_rng(1).normal(3.0, 0.7, 20_000)
    assert abs(robust_sd(x) - 0.7) < 0.02
    x[:500] = 1e6  # a few gross outliers barely move it
    assert abs(robust_sd(x) - 0.7) < 0.05
