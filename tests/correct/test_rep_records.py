"""``CorrectionResult.rep_records()`` (whole-column conversion) gives exactly the rows the
value-by-value conversion gives: Python scalars, NaN/inf as None, every column type the
per-movement table holds; on generated tables and on corrected simulated sessions."""

from __future__ import annotations

import pytest

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.result import CorrectionResult
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session


def _by_value(rep_columns: dict) -> list[dict]:
    """The rows built one value at a time (the reference)."""
    keys = list(rep_columns)
    n = len(rep_columns[keys[0]]) if keys else 0
    out = []
    for i in range(n):
        row = {}
        for k in keys:
            v = rep_columns[k][i]
            v = v.item() if hasattr(v, "item") else v
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            row[k] = v
        out.append(row)
    return out


def _same(a: list[dict], b: list[dict]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b):
        assert list(ra) == list(rb)
        for k in ra:
            assert type(ra[k]) is type(rb[k]), (k, ra[k], rb[k])
            assert ra[k] == rb[k], (k, ra[k], rb[k])


def _result(cols: dict) -> CorrectionResult:
    return CorrectionResult(columns={}, rep_columns=cols, summary={}, provenance={}, model=None)


_KINDS = st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.int8, np.bool_, "U7"])


@st.composite
def _tables(draw):
    n = draw(st.integers(0, 40))
    cols = {}
    for j in range(draw(st.integers(0, 6))):
        kind = draw(_KINDS)
        if kind == "U7":
            arr = np.asarray(draw(st.lists(st.sampled_from(["ccw", "cw", "con", "ecc", ""]),
                                           min_size=n, max_size=n)), dtype="U7")
        elif kind in (np.float64, np.float32):
            arr = draw(hnp.arrays(kind, n, elements=st.floats(allow_nan=True,
                                                               allow_infinity=True,
                                                               width=32 if kind is np.float32
                                                               else 64)))
        else:
            arr = draw(hnp.arrays(kind, n))
        cols[f"c{j}"] = arr
    if draw(st.booleans()) and n:
        cols["listed"] = [draw(st.one_of(st.none(), st.floats(), st.text(max_size=3)))
                          for _ in range(n)]
        cols["objects"] = np.asarray([np.float64("nan")] + [1.5] * (n - 1), dtype=object)
    return cols


@pytest.mark.slow
@settings(max_examples=80, deadline=None)
@given(_tables())
def test_generated_tables_give_the_same_rows(cols):
    _same(_result(cols).rep_records(), _by_value(cols))


def test_corrected_sessions_give_the_same_rows():
    for i, (speeds, reps, contraction) in enumerate([([60.0], 3, "concentric"),
                                                      ([60.0, 180.0], 5, "con-ecc"),
                                                      ([300.0], 20, "fixed")]):
        spec = SimulationSpec(speeds_dps=speeds, reps=reps, torques_nm=[120.0], fs_hz=200.0,
                              noise_nm=0.4, seed=i, contraction=contraction)
        model = Model("offset+gravity", E=0.06, phi_deg=95, limb_mass_kg=4.0, limb_com_m=0.2)
        res = correct_session(session_from_frame(simulate_session(model, spec)), model)
        rows = res.rep_records()
        assert len(rows) == res.summary["n_movements"] > 0
        _same(rows, _by_value(res.rep_columns))
    iso = SimulationSpec(protocol="isometric", n_angles=3, reps=2, noise_nm=0.3, seed=7)
    res = correct_session(session_from_frame(simulate_session(Model("offset", E=0.05), iso)),
                          Model("offset", E=0.05))
    _same(res.rep_records(), _by_value(res.rep_columns))
