"""A warning or note is a structured object (isocorrect.messages.Message): its words, a kind,
a stable code, the keywords it concerns and a value. It behaves as its text wherever text is
used, keeps its fields across processes and prefixes, and the command line names options
from the keywords a message says it concerns, and gives the codes with ``--json``."""

from __future__ import annotations

import json
import pickle
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from _cli import run, short_run as _short
from isocorrect.cli.common import with_options, worded_record
from isocorrect.errors import ParameterError
from isocorrect.messages import Message, keywords_in, note, prefixed, problem, records, warning

DOCS = Path(__file__).resolve().parents[2] / "docs" / "messages.md"


def documented_codes() -> dict[str, str]:
    """Code → kind, as docs/messages.md lists them."""
    rows = re.findall(r"^\| `([a-z0-9_.]+)` \| (\w+) \|", DOCS.read_text(encoding="utf-8").split("## Codes")[1],
                      flags=re.M)
    return dict(rows)


def test_a_message_is_its_text():
    w = warning("correct.noise_not_estimated", "too short: give `noise_nm` to include it",
                value=12)
    assert w == "too short: give `noise_nm` to include it"
    assert isinstance(w, str) and hash(w) == hash(str(w))
    assert json.dumps([w]) == json.dumps(["too short: give `noise_nm` to include it"])
    assert "; ".join([w, "x"]).startswith("too short")
    assert (w.kind, w.code, w.params, w.value) == \
        ("warning", "correct.noise_not_estimated", ("noise_nm",), 12)


def test_the_keywords_come_from_the_backticks_once_each_in_order():
    assert keywords_in("give `limb_mass_kg` and `limb_com_m` (or `limb_mass_kg`)") == \
        ("limb_mass_kg", "limb_com_m")
    assert note("a.b", "no keyword here").params == ()
    assert warning("a.b", "`x` and `y`", params=["y"]).params == ("y",)


def test_kind_is_checked():
    assert problem("calibrate.x", "t").kind == "problem"
    with pytest.raises(ValueError, match="kind"):
        Message("t", kind="error", code="a.b")


def test_prefixing_keeps_the_fields_and_plain_text_gets_none():
    w = warning("read.unit_assumed", "no unit for `torque`", value="N·m")
    p = w.prefixed("a.csv: ")
    assert p == "a.csv: no unit for `torque`"
    assert (p.code, p.kind, p.value, p.params) == (w.code, w.kind, w.value, w.params)
    both = prefixed("b: ", [w, "plain"])
    assert both[0].code == "read.unit_assumed" and both[1] == "b: plain"
    assert not isinstance(both[1], Message)
    assert records(both)[1] == {"kind": None, "code": None, "params": [], "value": None,
                                "text": "b: plain"}
    assert records([w])[0]["value"] == "N·m"


def _round_trip(messages):
    return [(m, m.kind, m.code, m.params, m.value) for m in messages]


def test_messages_cross_processes_with_their_fields():
    ms = [warning("a.b", "`noise_nm` x", value=np.float64(0.5)),
          note("c.d", "n", value={"k": 1})]
    again = pickle.loads(pickle.dumps(ms))
    assert [(m.kind, m.code, m.params, m.value) for m in again] == \
        [(m.kind, m.code, m.params, m.value) for m in ms]
    with ProcessPoolExecutor(1) as pool:
        back = pool.submit(_round_trip, ms).result()
    assert [b[2] for b in back] == ["a.b", "c.d"] and back[0][4] == 0.5


def test_the_command_line_names_only_the_keywords_a_message_concerns():
    flags, known = {}, {"--noise-nm", "--fs"}
    w = warning("a.b", "give `noise_nm` or `fs_hz`")
    assert with_options(w, flags, known) == "give --noise-nm or --fs"
    # a message that says it concerns only `fs_hz`: `noise_nm` stays as written
    only = warning("a.b", "give `noise_nm` or `fs_hz`", params=["fs_hz"])
    assert with_options(only, flags, known) == "give `noise_nm` or --fs"


def test_an_error_carries_its_parameter_and_the_keywords_it_names():
    e = ParameterError("`offset_cm` needs `arm_length_cm`", param="offset_cm")
    assert e.params == ("offset_cm", "arm_length_cm")
    assert ParameterError("bad").params == ()


def test_json_records_give_the_codes_beside_the_words():
    w = warning("correct.noise_not_estimated", "give `noise_nm`")
    rec = worded_record({"warnings": [w, "plain"], "notes": [], "other": {"notes": [w]}})
    assert rec["warning_codes"] == ["correct.noise_not_estimated", None]
    assert rec["note_codes"] == [] and rec["other"]["note_codes"] == [w.code]


def test_apply_json_gives_documented_codes_in_the_order_of_the_words(tmp_path, capsys):
    code, out, err = run(["apply", _short(tmp_path), "--E", "0.05", "--phi-deg", "90",
                          "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    known = documented_codes()
    for key, codes in (("warnings", "warning_codes"), ("notes", "note_codes")):
        assert len(doc[codes]) == len(doc[key])
        assert all(c in known for c in doc[codes]), doc[codes]
    i = doc["warning_codes"].index("correct.noise_not_estimated")
    assert "sensor noise not estimated" in doc["warnings"][i]
    assert doc["warnings"][i].endswith("give --noise-nm to include it")
    assert "correct.arm_length_assumed" in doc["note_codes"]


def test_a_batch_gives_each_files_codes(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    _short(folder)
    code, out, err = run(["apply", folder, "--E", "0.05", "--phi-deg", "90", "--out",
                          tmp_path / "out", "--json"], capsys)
    assert code == 0, err
    (f,) = json.loads(out)["files"]
    assert "correct.noise_not_estimated" in f["warning_codes"]
    assert len(f["warning_codes"]) == len(f["warnings"])
