"""A CSV written in blocks on threads has exactly the bytes of the same table written in one
pass, whatever the block size against the row count (0 rows, one, a block's edge, many
blocks), with float, integer, bool and text columns."""

from __future__ import annotations

import io

import numpy as np
import pytest

import isocorrect.io.write as w


def _cols(n: int, rng) -> dict:
    return {"time_s": np.arange(n) / 1000.0, "x": rng.normal(size=n) * 1e3,
            "rep": rng.integers(0, 9, n).astype(np.int64),
            "flag": (rng.random(n) < 0.5).astype(np.int8),
            "phase": np.asarray(rng.choice(["con", "ecc", "rest", "passive"], n), dtype="U7"),
            "nan_some": np.where(rng.random(n) < 0.1, np.nan, rng.random(n))}


def _csv(cols: dict, block: int, monkeypatch) -> bytes:
    monkeypatch.setattr(w, "CSV_BLOCK_ROWS", block)
    buf = io.BytesIO()
    w._write_csv_blocks(cols, buf)
    return buf.getvalue()


@pytest.mark.parametrize("n", [0, 1, 6, 7, 8, 50, 301])
@pytest.mark.parametrize("block", [1, 7, 64])
def test_blocks_give_the_bytes_of_one_pass(n, block, monkeypatch):
    cols = _cols(n, np.random.default_rng(n * 31 + block))
    one = _csv(cols, 10 ** 9, monkeypatch)
    assert _csv(cols, block, monkeypatch) == one
    lines = one.decode().splitlines()
    assert len(lines) == n + 1 and lines[0].startswith('"time_s"')
