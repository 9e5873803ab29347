"""Cybex/HUMAC exports as clinics hold them: auxiliary columns blank, partly blank, missing or
garbage, columns in another order, no closing row, trailing blank lines, CRLF or LF, the
subject's name at the end of the file name. Each variant is generated from the real exports
and must read to the same samples as an independent reading with the csv module."""

from __future__ import annotations

import random

import numpy as np
import pytest

from _cybex_variants import _core_index, _expected_samples, _real_cybex, _table, _variants, _write

from isocorrect.io.readers import read_session


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_every_variant_reads_to_the_same_samples(real_data, tmp_path, seed):
    rng = random.Random(seed)
    for path in _real_cybex(real_data):
        header, rows = _table(path)
        for k, (label, h, r, opts) in enumerate(_variants(header, rows, rng)):
            # the subject's name moved to the end of the file name, as renamed exports have it
            stem = path.stem.split(" ", 1)[1] + " Doe"
            p = _write(tmp_path, f"{k} {stem}.csv", h, r, **opts)
            s = read_session(p)
            want = _expected_samples(h, r)
            assert s.time_s.size == want.shape[0], (path.name, label)
            np.testing.assert_allclose(s.time_s, want[:, 0], err_msg=f"{path.name}: {label}")
            torque_unit = 0.3048 * 4.4482216152605 if "Foot" in h[_core_index(h)[2]] else 1.0
            np.testing.assert_allclose(np.abs(s.torque_nm), np.abs(want[:, 2]) * torque_unit,
                                       rtol=1e-12, err_msg=f"{path.name}: {label}")
            if label.startswith("garbage"):
                assert any("ignored" in w for w in s.warnings), (path.name, label, s.warnings)


def test_blank_half_repetition_cells_before_the_first_movement(real_data):
    """The 180 °/s export leaves End Pnt 0 blank in its first rows: those samples belong to no
    movement (-1), and the movement count is the number of marker values the file uses."""
    path = real_data / "cybex" / "Tim 10_59_09 AM 180 5 Right 2.csv"
    header, rows = _table(path)
    j = header.index("End Pnt 0")
    cells = [r[j] for r in rows[:-1]]
    s = read_session(path)
    marker = s.extra["rep_marker"]
    assert marker.size == len(cells)
    assert all(m == -1 for m, c in zip(marker, cells) if c == "")
    assert all(m == int(c) for m, c in zip(marker, cells) if c != "")
    assert s.metadata["movements"] == len({c for c in cells if c != ""})
