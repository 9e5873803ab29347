"""`progress` on the real CON-TREX exports: one subject's two test days ten months apart.

The folder is corrected into tmp_path with `apply`; the visits, their dates and order, the sides
and the change rows are checked against the files' headers (read from their bytes), and the
tidy table against its documented schema (docs/commands/progress.md)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from _cli import run

pd = pytest.importorskip("pandas")

ROOT = Path(__file__).resolve().parents[2]
CALIBRATION = ["--E", "0.05", "--phi-deg", "90", "--arm-length-cm", "40", "--E-sd", "0.01",
               "--phi-sd-deg", "8"]
PANDAS = {"string": ("str", "object", "string"), "int64": ("int64",), "double": ("float64",),
          "bool": ("bool",)}


def header(path: Path) -> dict:
    """Test date (ISO) and side of a CON-TREX file, from its bytes."""
    data = path.read_bytes()
    d, mo, y = re.split(rb"[./]", re.search(rb"^date \(dd/mm/yyyy\)\t([^\r\n]*)", data,
                                            re.M)[1].strip())
    side = re.search(rb"^side\t[^\t]*\t([^\r\n]*)", data, re.M)[1].strip().decode().lower()
    return {"test_date": f"{y.decode()}-{int(mo):02d}-{int(d):02d}", "side": side}


def doc_schema() -> dict[str, str]:
    text = (ROOT / "docs" / "commands" / "progress.md").read_text(encoding="utf-8")
    block = text.split("<!-- schema: progress -->", 1)[1].split("\n\n", 1)[0]
    return dict(re.findall(r"^\|\s*`([^`]+)`\s*\|\s*(\w+)\s*\|", block, re.M))


@pytest.fixture(scope="module")
def corrected(tmp_path_factory):
    from conftest import real_data_dir
    from isocorrect.cli.main import main

    out = tmp_path_factory.mktemp("contrex_corrected")
    try:
        main(["-q", "apply", str(real_data_dir() / "contrex"), *CALIBRATION, "--out", str(out)])
    except SystemExit as exc:
        assert exc.code == 0
    return out


def test_two_visits_in_order_with_their_sides_and_a_change_per_side_muscle_at_60(
        corrected, real_data, tmp_path, capsys):
    heads = {f.name: header(f) for f in (real_data / "contrex").glob("*.CTM")}
    days = sorted({h["test_date"] for h in heads.values()})
    assert len(days) == 2
    code, out, err = run(["progress", corrected, "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert [v["visit"] for v in doc["visits"]] == days and doc["visits"][0]["baseline"]
    for v in doc["visits"]:
        want = {n for n, h in heads.items() if h["test_date"] == v["visit"]}
        assert set(v["files"]) == want
        assert v["sides"] == sorted({heads[n]["side"] for n in want})
    # both days test both sides concentrically at 60 °/s: one change per side and muscle
    rows = [r for r in doc["changes"] if r["measure"] == "peak_torque"]
    got = {(r["side"], r["muscle"], r["contraction"], r["speed_dps"]) for r in rows}
    assert got == {(s, m, "con", 60.0) for s in ("left", "right")
                   for m in ("extensor", "flexor")}
    for r in rows:
        assert (r["from_visit"], r["to_visit"]) == tuple(days)
        assert r["change"] == pytest.approx(r["to_value"] - r["from_value"])
        assert r["call"] in ("improved", "worse", "no detectable change")
        assert r["same_calibration"] and "within-session" in r["srd_source"]
    assert {r["measure"] for r in doc["changes"]} >= {"work", "hq_conventional", "lsi"}


def test_terminal_table_names_the_visits_and_no_personal_data(corrected, capsys):
    code, out, err = run(["progress", corrected], capsys)
    assert code == 0, err
    assert "visit 2024-10-29 (baseline)" in out and "visit 2025-08-21" in out
    assert "peak torque" in out and "SRD from this patient's within-session variation" in out
    assert "jonni" not in (out + err).lower()


@pytest.mark.parametrize("ext", [".csv", ".parquet"])
def test_the_tidy_table_has_the_documented_schema(corrected, tmp_path, capsys, ext):
    schema = doc_schema()
    from isocorrect.study.progress import PROGRESS_SCHEMA

    assert schema == PROGRESS_SCHEMA
    path = tmp_path / f"progress{ext}"
    code, _, err = run(["progress", corrected, "-o", path, "--srd-pct", "peak=12"], capsys)
    assert code == 0, err
    df = pd.read_parquet(path) if ext == ".parquet" else pd.read_csv(path)
    assert list(df.columns) == list(schema)
    for col, typ in schema.items():
        assert str(df[col].dtype) in PANDAS[typ], (col, df[col].dtype)
    peak = df[df.measure == "peak_torque"]
    assert (peak.srd_pct.round(6) == 12.0).all()
    if ext == ".csv":
        prov = json.loads((tmp_path / "progress.csv.provenance.json").read_text())
        assert prov["command"] == "progress" and len(prov["inputs"]) == 9


def test_bad_inputs_and_options_are_one_line(corrected, tmp_path, capsys):
    code, _, err = run(["progress", tmp_path / "none"], capsys)
    assert code == 1 and err.count("\n") == 1 and "none" in err
    code, _, err = run(["progress", corrected, "--baseline", "2020-01-01"], capsys)
    assert code == 2 and "--baseline" in err and "2024-10-29" in err
    code, _, err = run(["progress", corrected, "--srd-pct", "speed=3"], capsys)
    assert code == 2 and "--srd-pct" in err
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    code, _, err = run(["progress", bad], capsys)
    assert code == 1 and "bad.csv" in err and "Traceback" not in err


def test_a_later_baseline_and_the_study_table_give_the_same_visits(corrected, tmp_path, capsys):
    code, _, err = run(["summarize", corrected, "-o", tmp_path / "o.csv"], capsys)
    assert code == 0, err
    code, out, err = run(["progress", tmp_path / "o.csv", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert [v["visit"] for v in doc["visits"]] == ["2024-10-29", "2025-08-21"]
    assert "progress.from_table" in doc["note_codes"]
    code, out, _ = run(["progress", corrected, "--json", "--baseline", "2025-08-21"], capsys)
    assert json.loads(out)["changes"] == []
