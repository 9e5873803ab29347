"""The order the per-label medians sort samples in is ``numpy.lexsort``'s, to the sample.

``order_within_labels`` (one stable sort of (label, value) pairs) against
``np.lexsort((values, labels))`` on generated labels (in runs as the segmentation makes
them, or shuffled) and values with ties, signed zeros, infinities and NaN; and
``label_median`` against ``numpy.median`` label by label.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect.segment.arrays import label_median, order_within_labels


def _case(seed: int, n: int, k: int, runs: bool, kind: str):
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, k, n)
    if runs:
        labels = np.sort(labels)
    values = rng.standard_normal(n)
    if kind == "ties":
        values = np.round(values, 1)
    elif kind == "zeros":
        values = rng.choice([-0.0, 0.0, 2.0, -2.0], n)
    elif kind in ("inf", "nan") and n:
        values[rng.integers(0, n, max(1, n // 20))] = np.inf if kind == "inf" else np.nan
    return values, labels


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(0, 500), k=st.integers(1, 40),
       runs=st.booleans(), kind=st.sampled_from(["plain", "ties", "zeros", "inf", "nan"]))
def test_the_order_is_lexsorts(seed, n, k, runs, kind):
    values, labels = _case(seed, n, k, runs, kind)
    assert np.array_equal(order_within_labels(values, labels), np.lexsort((values, labels)))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 500), k=st.integers(1, 30))
def test_label_medians_are_numpys(seed, n, k):
    values, labels = _case(seed, n, k, True, "ties")
    got = label_median(values, labels, k + 2, np.full(k + 2, -7.0))
    for j in range(k + 2):
        inside = values[labels == j]
        assert got[j] == (np.median(inside) if inside.size else -7.0)
