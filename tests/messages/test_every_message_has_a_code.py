"""Whatever the command line reports, every warning, note and problem it gives with --json
carries a documented code: the messages come from isocorrect.messages all the way from the
reader to the output, over the real exports, the bundled samples and each command."""

from __future__ import annotations

import pytest

import json
import re
from pathlib import Path

from _cli import run
from conftest import real_data_dir

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "messages.md"
CODE_KEYS = {"warning_codes": "warnings", "note_codes": "notes", "problem_codes": "problems"}


def _documented() -> set[str]:
    return set(re.findall(r"^\| `([a-z0-9_.]+)` \|", DOCS.read_text(encoding="utf-8").split("## Codes")[1],
                          flags=re.M))


def _code_lists(doc, where="$"):
    """Every (place, codes, texts) of a JSON document."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k in CODE_KEYS:
                yield where, v, doc[CODE_KEYS[k]]
            elif k != "provenance":
                yield from _code_lists(v, f"{where}.{k}")
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _code_lists(v, f"{where}[{i}]")


def _check(doc) -> list[str]:
    known = _documented()
    seen = []
    for where, codes, texts in _code_lists(doc):
        assert len(codes) == len(texts), where
        for c, t in zip(codes, texts):
            assert c in known, (where, c, t)
        seen += codes
    return seen


def test_a_real_clinic_folder(tmp_path, capsys):
    real = real_data_dir()
    code, out, err = run(["apply", real, "--E", "0.05", "--phi-deg", "90",
                          "--arm-length-cm", "40", "--out", tmp_path / "out", "--json"],
                         capsys)
    assert code in (0, 1), err
    doc = json.loads(out)
    assert sum(f["status"] == "ok" for f in doc["files"]) >= 10
    seen = _check(doc)
    assert any(c.startswith("read.") for c in seen), seen
    assert any(c.startswith("correct.") for c in seen), seen


@pytest.mark.slow
def test_each_real_file_alone_and_inspected(capsys):
    real = real_data_dir()
    files = [p for p in sorted(real.rglob("*")) if p.suffix.lower() in (".csv", ".ctm")]
    assert files
    for f in files:
        code, out, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90",
                              "--arm-length-cm", "40", "--json"], capsys)
        assert code == 0, err
        _check(json.loads(out))
        code, out, err = run(["inspect", f, "--json"], capsys)
        assert code == 0, err
        _check(json.loads(out))


@pytest.mark.slow
def test_the_tutorial_run_through_compare_diagnose_and_estimate_offset(tmp_path, capsys):
    run_file = ROOT / "sample_data" / "tutorial" / "knee_phantom_run.csv"
    seen = []
    for args in (["compare", run_file, "--model", "offset", "--model", "offset+strap"],
                 ["diagnose", run_file, "--steps", "1"],
                 ["estimate-offset", run_file, "--method", "reference", "--arm-length-cm",
                  "40", "--out", tmp_path / "cal.toml"]):
        code, out, err = run([*args, "--json"], capsys)
        assert code == 0, (args, err)
        seen += _check(json.loads(out))
    assert seen, "the tutorial run gives no message at all"
