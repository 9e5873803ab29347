"""The segmentation's warnings and notes are structured messages (isocorrect.messages).

Synthetic sessions built here trigger each of them with a known truth (a weak sweep taken as
passive, a stated count that differs, the file's largest torque outside every movement,
holds left out next to sweeps, movements outside the file's markers or after its last
repetition); the real exports give the rest (machine returns, torque at reversals, short
sweeps inside a marked movement). Each must be a Message of kind warning (``warnings``) or
note (``notes``), with a ``segment.`` code of the documented form, the count or torque its
text names as its value, and its fields kept through pickling.
"""

from __future__ import annotations

import pickle
import re

import numpy as np

from isocorrect.io.readers import read_session
from isocorrect.io.readers.summary import segmentation
from isocorrect.messages import Message
from isocorrect.segment import segment

CODE = re.compile(r"^segment(\.[a-z0-9_]+)+$")


def _checked(seg) -> dict[str, list[Message]]:
    """Code → messages of ``seg``, each checked for its kind, code and pickling."""
    out: dict[str, list[Message]] = {}
    for kind, ms in (("warning", seg.warnings), ("note", seg.notes)):
        for m in ms:
            assert isinstance(m, Message), f"a bare string: {m!r}"
            assert m.kind == kind and CODE.match(m.code), (m.kind, m.code)
            back = pickle.loads(pickle.dumps(m))
            assert (str(back), back.kind, back.code, back.value) == \
                (str(m), m.kind, m.code, m.value)
            out.setdefault(m.code, []).append(m)
    return out


def _two_sweeps(second_nm: float):
    """10 s at 100 Hz: a 100 N·m sweep at 1–3 s, a sweep back at 5–7 s with ``second_nm``."""
    t = np.arange(1000) * 0.01
    first, back = (t > 1) & (t < 3), (t > 5) & (t < 7)
    vel = np.where(first, 1.0, 0.0) - np.where(back, 1.0, 0.0)
    c = np.where(first, 100.0, 0.0) + np.where(back, second_nm, 0.0)
    return t, vel, c


def test_a_weak_sweep_taken_as_passive_is_a_note():
    t, vel, c = _two_sweeps(-8.0)  # above the activity threshold, below 10 % of the largest
    (m,) = _checked(segment(t, vel, c))["segment.weak_as_passive"]
    assert m.value == 1 and m.startswith("1 movement(s) with torque below 10%")


def test_a_count_that_differs_and_a_peak_outside_are_warnings():
    t, vel, c = _two_sweeps(0.0)
    c[900] = 150.0  # the file's largest, at 9 s, outside the one sweep
    codes = _checked(segment(t, vel, c, metadata={"repetitions_in_name": 5,
                                                   "termination_repetitions": 1}))
    (m,) = codes["segment.count_differs"]  # the protocol's 1 agrees: no warning for it
    assert m.value == 1 and m.startswith("1 repetitions found, but the file name states 5")
    (m,) = codes["segment.largest_torque_outside"]
    assert m.value == 150.0 and "(150.0 N·m at 9.00 s)" in m


def _holds_next_to_sweeps():
    """Holds of 2.3 s at 150 N·m right after each of three 150 N·m sweeps (60 °/s)."""
    angle, torque = [np.full(300, -90.0)], [np.r_[np.zeros(20), np.full(230, 150.0),
                                                  np.zeros(50)]]
    for a0 in (-90.0, -60.0, -30.0):
        sweep = np.linspace(a0, a0 + 30.0, 50, endpoint=False)
        angle += [sweep, np.full(300, a0 + 30.0)]
        torque += [np.full(50, 150.0), np.r_[np.zeros(20), np.full(230, 150.0), np.zeros(50)]]
    a, c = np.concatenate(angle), np.concatenate(torque)
    t = np.arange(a.size) / 100.0
    return t, np.radians(np.gradient(a, t)), c


def test_holds_left_out_next_to_sweeps_are_a_warning():
    t, vel, c = _holds_next_to_sweeps()
    codes = _checked(segment(t, vel, c))
    (m,) = codes["segment.holds_left_out"]
    assert m.value == 3 and m.startswith("3 still stretch(es)")


def test_movements_outside_the_markers_are_notes():
    t, vel, c = _two_sweeps(-100.0)
    rep = np.where(t > 4, 1, 0)  # the first sweep before the markers start: positioning
    (m,) = _checked(segment(t, vel, c, {"rep": rep}))["segment.outside_markers"]
    assert m.value == 1 and m.startswith("1 movement(s) outside the file's repetition")


def test_real_exports_give_notes_and_warnings_as_messages(real_data):
    seen: dict[str, list[Message]] = {}
    for p in sorted((real_data / "cybex").glob("*.csv")) + sorted(
            (real_data / "contrex").glob("*.CTM")):
        for code, ms in _checked(segmentation(read_session(p))).items():
            seen.setdefault(code, []).extend(ms)
    assert {"segment.returns_left_out", "segment.reversal_torque_not_iso",
            "segment.short_sweeps_left_out", "segment.after_last_repetition",
            "segment.outside_markers"} <= set(seen)
    for m in seen["segment.returns_left_out"]:
        assert int(m.split(" ", 1)[0]) == m.value > 0
