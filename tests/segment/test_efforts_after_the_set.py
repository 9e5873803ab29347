"""What follows a CON-TREX set: the move to the end position is scored when the subject makes
an effort in it, and called the return only when its torque is not one. Checked on every real
CON-TREX session and on copies whose post-set movements have their torque scaled (the
rule is the torque against the set's own peaks, so the same session with a weaker push must
switch from "effort" to "return"), read with the csv module."""

from __future__ import annotations

import json

import numpy as np
import pytest

from isocorrect.cli.main import main

APPLY = ["--E", "0.05", "--phi-deg", "90", "--gravity", "perfect", "--json"]


def _apply(path, capsys, tmp_path):
    tmp_path.mkdir(parents=True, exist_ok=True)
    with pytest.raises(SystemExit) as ex:
        main(["apply", str(path), "-o", str(tmp_path / "o.csv"), *APPLY])
    out, err = capsys.readouterr()
    assert ex.value.code == 0, err
    return json.loads(out)


def _split(path):
    """(header lines through [data], data rows as lists of str, line ending)."""
    text = path.read_bytes().decode("cp1252")
    eol = "\r\n" if "\r\n" in text else "\n"
    lines = text.split(eol)
    i = lines.index("[data]") + 1
    return lines[:i], lines[i:], eol


def _markers(head):
    """Sample index where each movement marker starts ([markers by index])."""
    i = head.index("[markers by index]")
    out = []
    for ln in head[i + 1:]:
        if not ln.strip() or ln.startswith("["):
            break
        parts = ln.split("\t")
        if parts[0].lower().startswith("move"):
            out.extend(int(float(v)) for v in parts[1:] if v.strip())
    return sorted(out)


def _scaled_after(path, tmp_path, factor):
    """A copy with the torque after the set's last stated marker scaled by ``factor``."""
    head, data, eol = _split(path)
    start = _markers(head)[-1]  # the marker after the last complete repetition
    rows = []
    for k, ln in enumerate(data):
        parts = ln.split("\t")
        if k >= start and len(parts) >= 3 and parts[0].strip():
            parts[0] = f"{float(parts[0]) * factor:.3f}"
        rows.append("\t".join(parts))
    out = tmp_path / f"x{factor:g}_{path.name}"
    out.write_bytes(eol.join(head + rows).encode("cp1252"))
    return out


#: The sessions whose move to the end position is a push (from their own torque: the others,
#: CPM/eccentric protocols, end passively).
PUSHED = {"CTM380.CTM", "CTM384.CTM", "CTM388.CTM", "CTM389.CTM", "CTM905.CTM", "CTM907.CTM",
          "CTM914.CTM"}


@pytest.mark.parametrize("name", ["CTM380.CTM", "CTM384.CTM", "CTM387.CTM", "CTM388.CTM",
                                  "CTM389.CTM", "CTM397.CTM", "CTM905.CTM", "CTM907.CTM",
                                  "CTM914.CTM"])
def test_an_effort_after_the_set_is_scored_and_a_weak_one_is_a_return(real_data, capsys,
                                                                       tmp_path, name):
    path = real_data / "contrex" / name
    assert {p.name for p in (real_data / "contrex").glob("*.CTM")} >= {name}
    base = _apply(path, capsys, tmp_path / "b")
    set_reps = [r for r in base["repetitions"] if not r["after_set"]]
    after = [r for r in base["repetitions"] if r["after_set"]]
    n_set = len({r["rep"] for r in set_reps})
    if name not in PUSHED:  # nothing after the set is taken for an effort
        assert not after and not any("is an effort" in w for w in base["warnings"])
        return
    assert after, name  # each of these sessions ends with a push into the end position
    for r in after:
        same = [s["peak_torque_raw_nm"] for s in set_reps
                if s["motion_direction"] == r["motion_direction"]]
        assert r["peak_torque_raw_nm"] >= 0.5 * float(np.median(same))
        assert r["rep"] == n_set + 1
        assert any(w for w in base["warnings"] if "effort" in w
                   and f"{r['peak_torque_raw_nm']:.1f} N·m" in w)
    # the same session with the push after the set at a fifth of its torque: a return
    weak = _apply(_scaled_after(path, tmp_path, 0.2), capsys, tmp_path / "w")
    assert not any(r["after_set"] for r in weak["repetitions"])
    assert len({r["rep"] for r in weak["repetitions"]}) == n_set
    assert any("return to the end position" in n for n in weak["notes"])
    # the set itself is the same either way
    assert [round(r["peak_torque_raw_nm"], 3) for r in weak["repetitions"]] == \
        [round(r["peak_torque_raw_nm"], 3) for r in set_reps]


def test_every_real_contrex_session_is_checked(real_data):
    """The parametrized list above is every CON-TREX session of the real folder."""
    names = {p.name for p in (real_data / "contrex").glob("*.CTM")}
    marks = test_an_effort_after_the_set_is_scored_and_a_weak_one_is_a_return.pytestmark
    listed = {v for m in marks if m.name == "parametrize" for v in m.args[1]}
    assert names == listed
