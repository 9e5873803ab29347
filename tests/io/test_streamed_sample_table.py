"""The per-sample table written block by block: the same file as the whole table written once.

A :class:`~isocorrect.correct.result.SampleTable` makes its columns from the arrays they
derive from, and ``write_columns`` writes it a block at a time without ever making the whole
table. For random lengths around the block sizes: its columns are those of the formulas
(angles in degrees and in the file's frame, bounds C ∓ z·SD or the Monte Carlo ones,
integer labels, the phase text); the CSV has the bytes of those columns written in one
block; the Parquet file the bytes of the whole columns written with the same row groups,
and their values; the sidecar's row count and SHA-256 are those of the file written, so that
a resume's check (``verify_output``) passes, and fails once the body is cut.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from hypothesis import given, settings
from hypothesis import strategies as st

import isocorrect.io.write as w
from isocorrect.correct.result import SAMPLE_COLUMNS, SampleTable
from isocorrect.segment.result import PHASES

PROV = {"tool": "isocorrect", "command": "apply", "created_utc": "2026-01-01T00:00:00+00:00",
        "inputs": {"x.csv": "0" * 64}}
FRAME = {"sign": -1.0, "zero_deg": 90.0}
Z = 1.959964


def _parts(n: int, rng, mc: bool) -> dict:
    sd = rng.random(n)
    sd[rng.random(n) < 0.05] = np.nan
    parts = {"time_s": np.arange(n) / 1000.0, "alpha_rad": rng.normal(size=n),
             "alpha_dot_rad_s": rng.normal(size=n) * 3, "torque_raw_nm": rng.normal(size=n) * 80,
             "correction_factor": 1 + 0.05 * rng.random(n),
             "gravity_residual_nm": rng.normal(size=n),
             "torque_corrected_nm": rng.normal(size=n) * 80, "torque_sd_nm": sd,
             "beta_rad": rng.normal(size=n), "rep": rng.integers(0, 5, n),
             "movement": rng.integers(0, 9, n),
             "phase": np.asarray(PHASES)[rng.integers(0, len(PHASES), n)],
             "constant_velocity": rng.random(n) < 0.5}
    if mc:
        parts["torque_lo_nm"] = parts["torque_corrected_nm"] - rng.random(n)
        parts["torque_hi_nm"] = parts["torque_corrected_nm"] + rng.random(n)
    return parts


def _expected(p: dict) -> dict:
    """The per-sample columns by their formulas, each made whole."""
    deg = np.pi / 180.0
    c, sd = p["torque_corrected_nm"], p["torque_sd_nm"]
    return {"time_s": p["time_s"], "angle_deg": p["alpha_rad"] / deg,
            "angle_file_deg": -1.0 * (p["alpha_rad"] / deg) + 90.0,
            "velocity_deg_s": p["alpha_dot_rad_s"] / deg,
            "torque_raw_nm": p["torque_raw_nm"], "correction_factor": p["correction_factor"],
            "gravity_residual_nm": p["gravity_residual_nm"], "torque_corrected_nm": c,
            "torque_lo_nm": p.get("torque_lo_nm", c - Z * sd),
            "torque_hi_nm": p.get("torque_hi_nm", c + Z * sd), "torque_sd_nm": sd,
            "limb_angle_deg": p["beta_rad"] / deg,
            "limb_angle_file_deg": -1.0 * (p["beta_rad"] / deg) + 90.0,
            # the clinical joint angle: the frame below names no joint, so none
            "joint_angle_deg": np.full(p["beta_rad"].shape, np.nan),
            "rep": p["rep"].astype(np.int64), "movement": p["movement"].astype(np.int64),
            "phase": p["phase"], "constant_velocity": p["constant_velocity"].astype(np.int8)}


def _write(cols, path: Path, csv_rows: int, group_rows: int) -> bytes:
    old = w.CSV_BLOCK_ROWS, w.WRITE_BLOCK_ROWS
    w.CSV_BLOCK_ROWS, w.WRITE_BLOCK_ROWS = csv_rows, group_rows
    try:
        w.write_columns(cols, path, PROV)
    finally:
        w.CSV_BLOCK_ROWS, w.WRITE_BLOCK_ROWS = old
    return path.read_bytes()


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 160), block=st.integers(16, 48), mc=st.booleans(),
       seed=st.integers(0, 2 ** 16))
def test_streamed_table_gives_the_bytes_of_one_write(n, block, mc, seed):
    parts = _parts(n, np.random.default_rng(seed), mc)
    table = SampleTable(parts, Z, FRAME)
    expected = _expected(parts)
    assert list(table) == list(SAMPLE_COLUMNS) and table.n_rows == n
    for k in SAMPLE_COLUMNS:  # the rows of any block are those of the whole column
        nan = k != "phase"
        assert np.array_equal(table.column(k, block, 2 * block), expected[k][block:2 * block],
                              equal_nan=nan)
        assert table[k].dtype == expected[k].dtype
        assert np.array_equal(table[k], expected[k], equal_nan=nan)
    assert np.array_equal(SampleTable(parts, Z, FRAME).block(0)["phase"], parts["phase"])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        one = _write(expected, tmp / "one.csv", 10 ** 9, 10 ** 9)
        assert _write(SampleTable(parts, Z, FRAME), tmp / "streamed.csv", block, block) == one
        whole = _write(expected, tmp / "whole.parquet", block, block)
        streamed = _write(SampleTable(parts, Z, FRAME), tmp / "s.parquet", block, block)
        assert streamed == whole
        got = pq.read_table(tmp / "s.parquet")
        assert got.num_rows == n and got.column_names == list(SAMPLE_COLUMNS)
        for k in SAMPLE_COLUMNS:
            v = got.column(k).to_numpy()
            want = np.round(expected[k], 6) if expected[k].dtype.kind == "f" else expected[k]
            assert np.array_equal(v, want.astype(v.dtype), equal_nan=v.dtype.kind == "f")
        for name in ("streamed.csv", "s.parquet"):  # what a resume checks before it skips
            out = w.read_provenance(tmp / name)["output"]
            assert out["rows"] == n
            assert out["sha256"] == w.file_sha256(tmp / name)
            assert w.verify_output(tmp / name) is None
        body = (tmp / "streamed.csv").read_bytes()
        (tmp / "streamed.csv").write_bytes(body[: len(body) // 2])
        assert w.verify_output(tmp / "streamed.csv") is not None
