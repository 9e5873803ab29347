"""The pyarrow path of the plain-table reader gives what the exact line-by-line path gives.

Large clean CSV/TSV tables are parsed with pyarrow (``plain._read_plain_fast``);
everything else goes through the exact path. Here both are run on the same
generated files (several layouts, units, delimiters, decimal comma, BOM, CRLF,
comment lines, preambles, text columns) and the Sessions must be identical:
the same SI arrays bit for bit, columns, units, warnings, metadata, extra
channels. Files with a bad cell must still give the exact path's error, with
the line and column where the defect was written.
"""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.errors import InputError
from isocorrect.io.readers import plain, read_session
from isocorrect.io.readers._common import decode, load

FT_LBF = 0.3048 * 0.45359237 * 9.80665  # ft·lbf in N·m, from the definitions
N = 4000  # rows: well above the size where the fast path is tried


def _signal(n=N, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 500.0
    w = 2 * np.pi / 2.5
    angle_deg = 45 + 35 * np.sin(w * t)
    speed_dps = 35 * w * np.cos(w * t)
    torque_nm = 60 * np.sin(w * t + 0.3) + rng.normal(0, 0.4, n)
    return t, angle_deg, speed_dps, torque_nm


def _table(header, cols, fmt, sep=",", decimal_comma=False):
    lines = [sep.join(header)]
    for row in zip(*cols):
        cells = [f % v if isinstance(f, str) else f(v) for f, v in zip(fmt, row)]
        if decimal_comma:
            cells = [c.replace(".", ",") for c in cells]
        lines.append(sep.join(cells))
    return lines


def _write(tmp_path, name, lines, *, newline="\n", encoding="utf-8", bom=False, before=()):
    text = newline.join(list(before) + list(lines)) + newline
    data = text.encode(encoding)
    if bom:
        data = b"\xef\xbb\xbf" + data
    p = tmp_path / name
    p.write_bytes(data)
    return p


def _exact(path, **kw):
    raw = load(path)
    text, enc = decode(raw)
    return plain._read_plain_exact(raw, text, encoding=enc, **kw)


def _fast(path, **kw):
    raw = load(path)
    text, enc = decode(raw)
    return plain._read_plain_fast(raw, text, encoding=enc, **kw)


def _same_array(a, b):
    if a is None or b is None:
        assert a is None and b is None
        return
    assert a.dtype == b.dtype and a.shape == b.shape
    if a.dtype == object:
        assert list(a) == list(b)
    else:
        assert np.array_equal(a, b, equal_nan=True)  # bit for bit


def _same_session(a, b):
    for f in ("time_s", "alpha_rad", "alpha_dot_rad_s", "torque_nm", "reference_torque_nm",
              "limb_angle_rad"):
        _same_array(getattr(a, f), getattr(b, f))
    for f in ("source", "dialect", "columns", "units", "frame", "gravity_corrected",
              "warnings", "sha256", "provenance", "gravity_table"):
        assert getattr(a, f) == getattr(b, f), f
    assert list(a.metadata) == list(b.metadata) and a.metadata == b.metadata
    assert list(a.extra) == list(b.extra)
    for k in a.extra:
        _same_array(a.extra[k], b.extra[k])


def _check_fast_equals_exact(path, **kw):
    fast = _fast(path, **kw)
    assert fast is not None, "the fast path should take this file"
    exact = _exact(path, **kw)
    _same_session(fast, exact)
    _same_session(read_session(path, **kw), exact)
    return fast


# --------------------------------------------------------------------------- clean files

def test_foreign_names_comma(tmp_path):
    t, a, v, q = _signal()
    lines = _table(["Time (ms)", "Angle [rad]", "Torque [ft-lb]", "Speed(deg/sec)"],
                   [t * 1000, np.radians(a), q / FT_LBF, v], ["%.3f", "%.8f", "%.6f", "%.5f"])
    p = _write(tmp_path, "foreign.csv", lines)
    s = _check_fast_equals_exact(p)
    # against the values written (independent of either path)
    np.testing.assert_allclose(s.time_s, t, atol=1e-9)
    np.testing.assert_allclose(s.alpha_rad, np.radians(a), atol=1e-8)
    np.testing.assert_allclose(s.torque_nm, q, atol=1e-5)
    np.testing.assert_allclose(s.alpha_dot_rad_s, np.radians(v), atol=1e-6)
    assert s.units == {"time": "ms", "angle": "rad", "torque": "ft·lbf", "velocity": "deg/s"}
    assert s.metadata["delimiter"] == "," and s.metadata["decimal_comma"] is False


def test_semicolon_decimal_comma_bom_crlf_comments(tmp_path):
    t, a, v, q = _signal(seed=1)
    lines = _table(["Zeit [s]", "Winkel [deg]", "Drehmoment [Nm]", "Geschwindigkeit [deg/s]"],
                   [t, a, q, v], ["%.4f", "%.3f", "%.3f", "%.3f"], sep=";",
                   decimal_comma=True)
    lines.insert(1, "# a comment between the header and the data")
    p = _write(tmp_path, "dec.csv", lines, newline="\r\n", bom=True,
               before=["# exported 2024-05-01", "", "# device: dynamometer"])
    s = _check_fast_equals_exact(p)
    assert s.metadata["decimal_comma"] is True and s.metadata["delimiter"] == ";"
    assert s.metadata["encoding"] == "utf-8-sig"
    np.testing.assert_allclose(s.torque_nm, q, atol=1e-3)


def test_tab_text_and_int_columns_cp1252(tmp_path):
    t, a, v, q = _signal(seed=2)
    phase = np.where(v > 0, "con", "ecc")
    rep = (t // 2.5).astype(int) + 1
    lines = _table(["Time (s)", "Position(Degrees)", "Torque (N·m)", "Speed(deg/sec)", "Phase",
                    "Rep"], [t, a, q, v, phase, rep],
                   ["%.4f", "%.2f", "%.2f", "%.2f", str, "%d"], sep="\t")
    p = _write(tmp_path, "tab.txt", lines, encoding="cp1252")
    s = _check_fast_equals_exact(p)
    assert s.metadata["encoding"] == "cp1252"
    assert list(s.extra["Phase"]) == list(phase)
    np.testing.assert_array_equal(s.extra["Rep"], rep.astype(float))


def test_pipe_preamble_no_units_no_velocity_overrides(tmp_path):
    t, a, v, q = _signal(seed=3)
    lines = _table(["time", "angle", "moment", "extra"], [t, a, q, q * 2],
                   ["%.4f", "%.2f", "%.2f", "%.1f"], sep="|")
    p = _write(tmp_path, "pipe.txt", lines, before=["Subject: Jane Doe", "Test: knee ext"])
    kw = dict(columns={"torque": "moment"}, angle_frame="knee")
    s = _check_fast_equals_exact(p, **kw)
    assert any("no velocity column" in w for w in s.warnings)
    assert any("no unit in the header" in w for w in s.warnings)
    assert s.frame["name"] == "knee"
    assert "Jane" not in repr(s.metadata)
    kw = dict(units={"torque": "ft-lb"}, fs_hz=500.0, columns={"time": "2", "angle": "2",
                                                                "torque": "3"})
    _same_session(read_session(p, **{**kw, "columns": {"torque": "moment"}}),
                  _exact(p, **{**kw, "columns": {"torque": "moment"}}))


def test_quoted_cells_spaces_after_delimiter_blank_lines(tmp_path):
    t, a, v, q = _signal(seed=4)
    lines = _table(['"Time (s)"', '"Angle (deg)"', '"Torque (Nm)"'], [t, a, q],
                   [lambda x: f'"{x:.4f}"', lambda x: f'"{x:.3f}"', lambda x: f'"{x:.3f}"'])
    p = _write(tmp_path, "quoted.csv", lines[:2000] + [""] + lines[2000:])
    _check_fast_equals_exact(p)
    lines = _table(["Time (s)", "Angle (deg)", "Torque (Nm)"], [t, a, q],
                   ["%.4f", "%.3f", "%.3f"], sep=", ")
    p = _write(tmp_path, "spaced.csv", lines)
    _check_fast_equals_exact(p)


def test_text_appearing_late_in_a_column_without_role(tmp_path):
    t, a, v, q = _signal(seed=5)
    marker = np.zeros(N, dtype=object)
    marker[:] = "0"
    marker[3000] = "start"
    lines = _table(["Time (s)", "Angle (deg)", "Torque (Nm)", "Marker"], [t, a, q, marker],
                   ["%.4f", "%.3f", "%.3f", str])
    p = _write(tmp_path, "marker.csv", lines)
    s = _check_fast_equals_exact(p)
    assert s.extra["Marker"].dtype == object and s.extra["Marker"][3000] == "start"


def test_simulated_file_in_own_layout(tmp_path):
    from isocorrect.cli.main import main

    out = tmp_path / "sim.csv"
    with pytest.raises(SystemExit) as e:
        main(["simulate", "-o", str(out), "--reps", "8", "--effects", "offset+gravity",
              "--set", "E=0.08", "--noise-nm", "0.5", "--seed", "3"])
    assert e.value.code == 0
    assert out.stat().st_size > plain.FAST_MIN_CHARS
    s = _check_fast_equals_exact(out)
    assert s.dialect == "simulated" and s.provenance["command"] == "simulate"
    assert set(s.extra) >= {"set", "rep", "phase"}


def test_empty_cell_in_a_column_without_role(tmp_path):
    t, a, v, q = _signal(seed=6)
    lines = _table(["Time (s)", "Angle (deg)", "Torque (Nm)", "Other"], [t, a, q, q],
                   ["%.4f", "%.3f", "%.3f", "%.2f"])
    lines[2500] = lines[2500].rsplit(",", 1)[0] + ","
    p = _write(tmp_path, "empty_extra.csv", lines)
    s = _check_fast_equals_exact(p)
    assert np.isnan(s.extra["Other"][2499]) and np.isfinite(np.delete(s.extra["Other"], 2499)).all()


@pytest.mark.parametrize("variant", ["nan_in_extra", "comment_in_data", "spaces_line",
                                     "whitespace_delimited", "odd_break"])
def test_unusual_files_fall_back_to_the_exact_result(tmp_path, variant):
    t, a, v, q = _signal(seed=6)
    sep = " " if variant == "whitespace_delimited" else ","
    header = ["time_s", "angle_deg", "torque_nm", "other"] if sep == " " else \
        ["Time (s)", "Angle (deg)", "Torque (Nm)", "Other"]
    lines = _table(header, [t, a, q, q], ["%.4f", "%.3f", "%.3f", "%.2f"], sep=sep)
    k = 2500
    if variant == "nan_in_extra":
        lines[k] = lines[k].rsplit(",", 1)[0] + ",NaN"
    elif variant == "comment_in_data":
        lines.insert(k, "# marker: rep 2")
    elif variant == "spaces_line":
        lines.insert(k, "   ")
    elif variant == "odd_break":
        lines[k] = lines[k] + "\x0c"
    p = _write(tmp_path, f"{variant}.csv", lines)
    assert _fast(p) is None
    _same_session(read_session(p), _exact(p))


# --------------------------------------------------------------------------- bad files

def _bad_file(tmp_path, variant):
    """A clean file with one defect; returns (path, line, column) where it was written."""
    t, a, v, q = _signal(seed=7)
    sep, dec = (";", True) if variant.startswith("dec_") else (",", False)
    lines = _table(["Time (ms)", "Angle [rad]", "Torque [ft-lb]", "Speed(deg/sec)"],
                   [t * 1000, np.radians(a), q / FT_LBF, v], ["%.3f", "%.7f", "%.5f", "%.4f"],
                   sep=sep, decimal_comma=dec)
    before = ["# comment"]
    k = 3100  # index in lines (0: header); file line = k + 1 + len(before)
    line, col = k + 1 + len(before), 3

    def set_cell(j, text):
        cells = lines[k].split(sep)
        cells[j] = text
        lines[k] = sep.join(cells)

    if variant in ("not_a_number", "dec_not_a_number"):
        set_cell(2, "12.3x" if not dec else "1.234,5")
    elif variant == "empty_cell":
        set_cell(2, "")
    elif variant == "nan_run":
        for i in range(k, k + 7):
            cells = lines[i].split(sep)
            cells[1] = "NaN"
            lines[i] = sep.join(cells)
        col = 2
    elif variant == "decreasing_time":
        set_cell(0, "1.000")
        col = 1
    elif variant == "extra_field":
        lines[k] += ",7"
        col = None
    elif variant == "truncated":
        lines[-1] = lines[-1].split(sep)[0]
        line, col = len(lines) + len(before), None
    p = _write(tmp_path, f"{variant}.csv", lines, before=before)
    return p, line, col


@pytest.mark.parametrize("variant", ["not_a_number", "dec_not_a_number", "empty_cell",
                                     "nan_run", "decreasing_time", "extra_field", "truncated"])
def test_bad_file_gives_the_exact_error_with_line_and_column(tmp_path, variant):
    p, line, col = _bad_file(tmp_path, variant)
    with pytest.raises(InputError) as fast_err:
        read_session(p)
    with pytest.raises(InputError) as exact_err:
        _exact(p)
    assert str(fast_err.value) == str(exact_err.value)
    e = fast_err.value
    assert e.path == str(p) and e.line == line and e.column == col
    assert "\n" not in str(e)
    if variant == "nan_run":
        assert "in 7 samples" in str(e)
    if variant == "decreasing_time":
        assert "decreasing" in str(e)


@pytest.mark.parametrize("comment", ["#c,3.9990,-70.005,60.0,1.0", "#,3.9990,1,2,3",
                                     "  # indented,1,2,3,4"])
def test_comment_with_as_many_delimiters_as_a_row_is_not_data(tmp_path, comment):
    # a comment line that pyarrow would cut into the right number of cells: the first
    # column has no role, so "#c" would pass as one of its text cells
    t, a, v, q = _signal(seed=8)
    aux = np.array([f"a{i % 3}" for i in range(N)], dtype=object)
    lines = _table(["aux", "time_s", "angle_deg", "velocity_deg_s", "torque_nm"],
                   [aux, t, a, v, q], ["%s", "%.4f", "%.3f", "%.3f", "%.3f"])
    lines.insert(2001, comment)  # between the rows at t = 3.998 s and 4.000 s
    p = _write(tmp_path, "comment_delims.csv", lines)
    assert _fast(p) is None
    s = read_session(p)
    _same_session(s, _exact(p))
    assert s.time_s.size == N  # the comment lines are not samples
    assert list(s.extra["aux"][:4]) == ["a0", "a1", "a2", "a0"]
    assert not any("#" in c for c in s.extra["aux"])
