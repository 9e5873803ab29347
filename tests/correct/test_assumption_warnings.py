"""Assumptions warned on every file they touch, and the call under the alternative on the page.

Variants of the real CON-TREX exports are made in tmp_path (the side in the header swapped,
the gravity table scaled): the left-side table's warning must follow the side the header
states, on every file that uses the table, and never come on a right file; the report must
show, beside a call the assumption decides, the call the file gives without the table, which
the test computes itself from a correction without the table.
"""

from __future__ import annotations

import dataclasses
import html
import re

import numpy as np
import pytest

from isocorrect.correct import correct_file
from isocorrect.correct.assumptions import alternatives_for
from isocorrect.correct.settings import settings_from_values
from isocorrect.report.session import write_reports

from conftest import real_data_dir

UNCONFIRMED = "correct.gravity_table_unconfirmed"
CTM = ("CTM380", "CTM384", "CTM387", "CTM388", "CTM389", "CTM397", "CTM905", "CTM907",
       "CTM914")
LEFT = {"CTM389", "CTM397", "CTM914"}


def _settings(**kw):
    return settings_from_values(offset_cm=3, arm_length_cm=40, phi_deg=100, **kw)


def _codes(res) -> list[str]:
    return [getattr(w, "code", None) for w in res.summary["warnings"]]


def _variant(src, dst, *, side=None, table_scale=None):
    """A copy of a CON-TREX export with its side and/or its gravity table changed."""
    text = src.read_bytes().decode("cp1252")
    lines = text.split("\r\n")
    out = []
    for ln in lines:
        parts = ln.split("\t")
        if side is not None and parts[0].strip().lower() == "side" and len(parts) >= 3:
            ln = "\t".join([parts[0], "1" if side == "left" else "0", side])
        if table_scale is not None and re.fullmatch(r"gravity \d+", parts[0].strip()):
            ln = "\t".join([parts[0]] + [f" {int(round(float(x) * table_scale))}"
                                         for x in parts[1:] if x.strip()])
        out.append(ln)
    dst.write_bytes("\r\n".join(out).encode("cp1252"))
    return dst


@pytest.mark.parametrize("name", CTM)
@pytest.mark.parametrize("swap", [False, True])
def test_left_table_warned_on_every_left_file(real_data, tmp_path, name, swap):
    src = real_data / "contrex" / f"{name}.CTM"
    side = "left" if name in LEFT else "right"
    if swap:
        side = "right" if side == "left" else "left"
        src = _variant(src, tmp_path / f"{name}.CTM", side=side)
    res = correct_file(src, _settings())
    assert res.summary["gravity_model"] == "table_in_reading"  # every one uses its table
    codes = _codes(res)
    assert (UNCONFIRMED in codes) == (side == "left"), (name, side, codes)
    assert codes.count(UNCONFIRMED) <= 1


def test_left_table_warned_when_table_asked_for(real_data):
    res = correct_file(real_data / "contrex" / "CTM914.CTM", _settings(gravity="table"))
    assert UNCONFIRMED in _codes(res)
    # the alternative does not use the table: no such warning on it
    res = correct_file(real_data / "contrex" / "CTM914.CTM", _settings(gravity="none"))
    assert UNCONFIRMED not in _codes(res)


def test_cybex_assumed_removed_and_table_limb(real_data):
    files = sorted((real_data / "cybex").glob("*.csv"))
    assert files
    plain = _settings()
    with_limb = _settings(body_mass_kg=70, height_cm=175)
    for f in files[:3]:
        codes = _codes(correct_file(f, plain))
        assert "correct.gravity_assumed_removed" in codes and UNCONFIRMED not in codes
        assert "correct.limb_from_table" not in codes
        assert "correct.limb_from_table" in _codes(correct_file(f, with_limb))
    # without a limb, 'none' would correct as 'perfect' does: nothing to compare
    assert alternatives_for(plain, correct_file(files[0], plain).summary["warnings"]) == []


def test_limb_from_table_not_warned_where_table_removed(real_data):
    res = correct_file(real_data / "contrex" / "CTM905.CTM",
                       _settings(body_mass_kg=70, height_cm=175))
    assert "correct.limb_from_table" not in _codes(res)  # the limb is not used


def _hq(res) -> float:
    """Flexor over extensor concentric peak at 60 °/s, from the per-repetition table."""
    r = res.reps
    sel = (r["kind"] == "dynamic") & (r["phase"] == "con")
    ext = r[sel & (r["torque_direction"] == "ccw")]["peak_torque_nm"].max()
    flex = r[sel & (r["torque_direction"] == "cw")]["peak_torque_nm"].max()
    return float(flex / ext)


def _assumed(page: str) -> str:
    m = re.search(r'<div class="callout" id="assumed">.*?</div>', page, re.S)
    return html.unescape(re.sub(r"<[^>]+>", " ", m.group(0))) if m else ""


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """Reports of the left CTM914 with its right partner CTM905, and of a copy of CTM914
    whose gravity table is scaled by 1.5."""
    real_data = real_data_dir()
    tmp = tmp_path_factory.mktemp("assumed")
    scaled = tmp / "scaled"
    scaled.mkdir()
    _variant(real_data / "contrex" / "CTM914.CTM", scaled / "CTM914.CTM", table_scale=1.5)
    out = tmp / "out"
    s = _settings()
    write_reports([real_data / "contrex" / "CTM914.CTM", real_data / "contrex" / "CTM905.CTM"],
                  s, out)
    write_reports([scaled / "CTM914.CTM"], s, tmp / "out_scaled")
    return {"left": (out / "CTM914_report.html").read_text(encoding="utf-8"),
            "right": (out / "CTM905_report.html").read_text(encoding="utf-8"),
            "scaled": (tmp / "out_scaled" / "CTM914_report.html").read_text(encoding="utf-8"),
            "scaled_path": scaled / "CTM914.CTM"}


@pytest.mark.slow
def test_page_shows_the_call_without_the_table(real_data, pages):
    s = _settings()
    main = _hq(correct_file(real_data / "contrex" / "CTM914.CTM", s))
    alt = _hq(correct_file(real_data / "contrex" / "CTM914.CTM",
                           dataclasses.replace(s, gravity="none")))
    # the unconfirmed table decides this call: low with it, normal without it
    assert main < 0.6 <= alt
    text = _assumed(pages["left"])
    assert f"{main:.3f} (low); without removing the unconfirmed left-side table: " \
           f"{alt:.3f} (normal)" in text, text
    ratios = re.search(r'<table id="ratios">.*?</table>', pages["left"], re.S).group(0)
    assert f"without removing the unconfirmed left-side table: {alt:.3f} (normal)" in \
        html.unescape(ratios)
    assert 'class="changed assumed"' in ratios or 'class="assumed"' in ratios
    # and the warning itself, on the page
    assert "left-side CON-TREX mapping of the machine&#x27;s gravity table is not confirmed" \
        in pages["left"]


def test_right_page_has_no_assumed_call(pages):
    assert _assumed(pages["right"]) == ""
    assert "not confirmed" not in pages["right"]


def test_scaled_table_moves_the_call_not_the_alternative(real_data, pages):
    s = _settings()
    none = dataclasses.replace(s, gravity="none")
    alt = _hq(correct_file(pages["scaled_path"], none))
    main = _hq(correct_file(pages["scaled_path"], s))
    # the alternative does not use the table: scaling it leaves that value where it was ...
    assert alt == pytest.approx(_hq(correct_file(real_data / "contrex" / "CTM914.CTM", none)),
                                abs=1e-9)
    # ... while the call that uses it moves further from the threshold
    assert main < _hq(correct_file(real_data / "contrex" / "CTM914.CTM", s)) < 0.6 <= alt
    assert f"{main:.3f} (low); without removing the unconfirmed left-side table: " \
           f"{alt:.3f} (normal)" in _assumed(pages["scaled"])


def test_alternatives_of_a_table_limb():
    from isocorrect.messages import warning

    s = _settings(body_mass_kg=70, height_cm=175)
    m = s.params["limb_mass_kg"]
    assert m == pytest.approx(0.061 * 70)  # Dempster via Winter, leg and foot
    w = [warning("correct.limb_from_table", "…", value=m)]
    alts = alternatives_for(s, w)
    assert [a.settings.params["limb_mass_kg"] for a in alts] == pytest.approx([0.8 * m, 1.2 * m])
    assert all(a.settings.params["limb_com_m"] == s.params["limb_com_m"] for a in alts)
    # a measured limb is no table's: no alternative, even if a warning said so
    given = _settings(limb_mass_kg=4.5, limb_com_cm=20)
    assert alternatives_for(given, w) == []
    # the weight not removed: `none`, with the limb given
    w = [warning("correct.gravity_assumed_removed", "…", value="perfect")]
    (alt,) = alternatives_for(given, w)
    assert alt.settings.gravity == "none" and alt.settings.params == given.params


def _mirrored_to_left(src, dst):
    """CTM387 (right, a passive trial the right rule fits) as a left file whose table the
    left rule maps to the same weighing: table'[k] = −table[2·zero − k] (the right rule reads
    k = zero + a, G = −table; the left one k = zero − a, G = +table)."""
    text = src.read_bytes().decode("cp1252")
    lines = text.split("\r\n")
    zero = next(int(float(ln.split("\t")[1])) for ln in lines
                if ln.split("\t")[0].strip().lower() == "anatomical zero")
    rows = {i: j for j, ln in enumerate(lines)
            for i in range(18) if ln.split("\t")[0].strip() == f"gravity {i}"}
    table = [float(x) for i in range(18) for x in lines[rows[i]].split("\t")[1:] if x.strip()]
    assert len(table) == 360
    mirrored = [-table[(2 * zero - k) % 360] for k in range(360)]
    for i in range(18):
        lines[rows[i]] = "\t".join([f"gravity {i}"] + [f" {int(v)}" for v in
                                                       mirrored[20 * i:20 * i + 20]])
    out = []
    for ln in lines:
        parts = ln.split("\t")
        if parts[0].strip().lower() == "side" and len(parts) >= 3:
            ln = "\t".join([parts[0], "1", "left"])
        out.append(ln)
    dst.write_bytes("\r\n".join(out).encode("cp1252"))
    return dst


def test_left_rule_confirmed_by_the_file_own_passive_phase(real_data, tmp_path):
    src = real_data / "contrex" / "CTM387.CTM"
    left = _mirrored_to_left(src, tmp_path / "CTM387.CTM")
    res = correct_file(left, _settings())
    codes = _codes(res)
    assert UNCONFIRMED not in codes and "read.gravity_table_other_mapping" not in codes
    notes = [getattr(n, "code", None) for n in res.summary["notes"]]
    assert "correct.gravity_table_confirmed" in notes
    # the same weighing is removed: the corrected torque is the right file's
    right = correct_file(src, _settings())
    assert np.allclose(res.columns["torque_corrected_nm"], right.columns["torque_corrected_nm"],
                       atol=1e-9)
    # the left passive trial itself is not confirmed by its passive phase: still warned
    assert UNCONFIRMED in _codes(correct_file(real_data / "contrex" / "CTM397.CTM", _settings()))


def test_unconfirmed_table_found_on_a_copy(real_data):
    from isocorrect.correct.gravity import table_unconfirmed
    from isocorrect.io.readers import read_session

    ses = read_session(real_data / "contrex" / "CTM914.CTM")
    assert table_unconfirmed(ses)
    ses.gravity_table = tuple(np.array(x, copy=True) for x in ses.gravity_table)
    assert table_unconfirmed(ses)  # the mapping is told by its values, not the object
    right = read_session(real_data / "contrex" / "CTM905.CTM")
    assert table_unconfirmed(right) is None
