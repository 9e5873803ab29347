"""``isocorrect summarize``: the documented schema is what pandas and pyarrow read back;
provenance from a sidecar or the CSV line; side from the original inputs."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.csv as pcsv
import pyarrow.parquet as pq
import pytest
from hypothesis import given, strategies as st

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--offset-sd-cm", "0.4",
        "--phi-sd-deg", "5", "--limb-mass-kg", "4.5", "--limb-com-cm", "20"]
PANDAS = {"string": ("str", "object", "string"), "int64": ("int64",), "double": ("float64",),
          "bool": ("bool",)}
ARROW = {"string": ("string", "large_string"), "int64": ("int64",), "double": ("double",),
         "bool": ("bool",)}


def doc_schema(name: str) -> dict[str, str]:
    """The schema table under ``<!-- schema: NAME -->`` in docs/summarize.md."""
    text = (ROOT / "docs" / "summarize.md").read_text(encoding="utf-8")
    block = text.split(f"<!-- schema: {name} -->", 1)[1].split("\n\n", 1)[0]
    rows = re.findall(r"^\|\s*`([^`]+)`\s*\|\s*(\w+)\s*\|", block, re.M)
    assert rows, f"no schema table for {name}"
    return dict(rows)


@pytest.fixture(scope="module")
def corrected(tmp_path_factory):
    out = tmp_path_factory.mktemp("corrected")
    from isocorrect.cli.main import main

    try:
        main(["-q", "apply", str(ROOT / "sample_data" / "clinic"), *OPTS, "--out", str(out)])
    except SystemExit as exc:
        assert exc.code == 0
    return out


def test_docs_schema_matches_the_library():
    from isocorrect.study.table import OUTCOME_SCHEMA, RATIO_SCHEMA

    assert doc_schema("outcomes") == OUTCOME_SCHEMA
    assert doc_schema("ratios") == RATIO_SCHEMA


@pytest.mark.parametrize("ext", ["parquet", "csv"])
def test_outputs_read_back_with_the_documented_schema(corrected, tmp_path, capsys, ext):
    out = tmp_path / f"outcomes.{ext}"
    code, stdout, err = run(["summarize", corrected, "-o", out], capsys)
    assert code == 0, err
    ratios = tmp_path / f"outcomes_ratios.{ext}"
    assert stdout.split() == [str(out), str(ratios)]
    for path, name in ((out, "outcomes"), (ratios, "ratios")):
        schema = doc_schema(name)
        df = pd.read_parquet(path) if ext == "parquet" else pd.read_csv(path)
        assert list(df.columns) == list(schema)
        for col, typ in schema.items():
            assert str(df[col].dtype) in PANDAS[typ], (name, col, df[col].dtype)
        table = pq.read_table(path) if ext == "parquet" else pcsv.read_csv(path)
        assert table.column_names == list(schema)
        for field in table.schema:
            assert str(field.type) in ARROW[schema[field.name]], (name, field.name, field.type)
        assert len(df) > 0
    df = pd.read_parquet(out) if ext == "parquet" else pd.read_csv(out)
    # one row per file × movement: the counts of the per-repetition tables
    n = sum(len(pd.read_csv(p, comment="#")) for p in corrected.rglob("*_corrected_reps.csv"))
    assert len(df) == n
    assert df["subject"].str.fullmatch(r"s-[0-9a-f]{12}").all()
    assert df["subject"].nunique() == 3  # one folder per patient
    assert set(df["side"]) == {"left", "right", "unknown"}
    assert (df["peak_torque_lo_nm"] <= df["peak_torque_nm"]).all()
    assert (df["calibration_id"].str.startswith("given-")).all()
    r = pd.read_parquet(ratios) if ext == "parquet" else pd.read_csv(ratios)
    assert {"hq_conventional", "hq_functional"} <= set(r["measure"])
    if ext == "csv":
        prov = json.loads((tmp_path / "outcomes.csv.provenance.json").read_text())
    else:
        prov = json.loads(pq.read_schema(out).metadata[b"isocorrect"])
    assert prov["command"] == "summarize" and len(prov["inputs"]) == 5


def test_first_line_provenance_is_read_too(corrected, tmp_path, capsys):
    """A table whose provenance is its first line (as stdout tables and earlier versions
    have it) instead of a ``NAME.provenance.json`` sidecar gives the same rows."""
    moved = tmp_path / "moved"
    shutil.copytree(corrected, moved)
    tables = list(moved.rglob("*_corrected_reps.csv"))
    assert tables
    for p in tables:
        side = p.with_name(p.name + ".provenance.json")
        prov = json.loads(side.read_text(encoding="utf-8"))
        side.unlink()
        p.write_text("# isocorrect-provenance: " + json.dumps(prov) + "\n"
                     + p.read_text(encoding="utf-8"), encoding="utf-8")
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    assert run(["summarize", corrected, "-o", a], capsys)[0] == 0
    assert run(["summarize", moved, "-o", b], capsys)[0] == 0
    pd.testing.assert_frame_equal(pd.read_parquet(a), pd.read_parquet(b))


def test_contrex_sides_from_the_original_inputs(real_data, tmp_path, capsys):
    src = tmp_path / "in"
    src.mkdir()
    for name in ("CTM380.CTM", "CTM389.CTM"):
        shutil.copy(real_data / "contrex" / name, src / name)
    corrected = tmp_path / "corrected"
    code, _, err = run(["-q", "apply", src, "--E", "0.06", "--arm-length-cm", "40", "--phi-deg", "100",
                        "--E-sd", "0.01", "--phi-sd-deg", "8", "--out", corrected], capsys)
    assert code == 0, err
    out = tmp_path / "o.parquet"
    assert run(["summarize", corrected, "-o", out], capsys)[0] == 0
    # the outputs alone say it: the reader's side is carried in their provenance
    alone = pd.read_parquet(out)
    assert dict(alone.groupby("source")["side"].first()) == {"CTM380.CTM": "right",
                                                             "CTM389.CTM": "left"}
    assert run(["summarize", corrected, "-o", out, "--inputs", src], capsys)[0] == 0
    df = pd.read_parquet(out)
    assert dict(df.groupby("source")["side"].first()) == {"CTM380.CTM": "right",
                                                          "CTM389.CTM": "left"}
    assert set(df["joint"]) == {"knee"} and df["subject"].nunique() == 1
    r = pd.read_parquet(tmp_path / "o_ratios.parquet")
    assert {"hq_conventional", "lsi", "deficit"} <= set(r["measure"])
    lsi = r[(r.measure == "lsi") & (r.muscle == "extensor")].iloc[0]
    left = df[(df.side == "left") & (df.muscle == "extensor")]["peak_torque_nm"].max()
    right = df[(df.side == "right") & (df.muscle == "extensor")]["peak_torque_nm"].max()
    assert lsi["corrected"] == pytest.approx(100 * left / right, rel=1e-6)
    # --side overrides
    assert run(["summarize", corrected, "-o", out, "--side", "CTM380=left",
                "--side", "CTM389.CTM=right"], capsys)[0] == 0
    df = pd.read_parquet(out)
    assert dict(df.groupby("source")["side"].first()) == {"CTM380.CTM": "left",
                                                          "CTM389.CTM": "right"}


def test_bad_folders(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    code, out, err = run(["summarize", tmp_path / "empty", "-o", tmp_path / "x.parquet"], capsys)
    assert code == 1 and err.count("\n") == 1 and "no corrected outputs" in err
    assert not (tmp_path / "x.parquet").exists()
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "a_corrected_reps.csv").write_text("rep,x\n1,2\n")
    code, _, err = run(["summarize", bad, "-o", tmp_path / "x.parquet"], capsys)
    assert code == 1 and "a_corrected_reps.csv" in err and "provenance" in err
    code, _, err = run(["summarize", bad, "-o", tmp_path / "x.txt"], capsys)
    assert code == 2


def test_cybex_names_never_reach_the_table(real_data, tmp_path, capsys):
    """Cybex exports named after their subject: the study table holds tags, sides from the
    names, and one subject for both files (the prefix, hashed), never the prefix itself."""
    src = tmp_path / "in"
    src.mkdir()
    for name in ("Tim 10_59_09 AM 60 5 Left 1.csv", "Tim 10_59_09 AM 180 5 Right 2.csv"):
        shutil.copy(real_data / "cybex" / name, src / name)
    corrected = tmp_path / "corrected"
    code, _, err = run(["-q", "apply", src, "--E", "0.05", "--arm-length-cm", "40",
                        "--phi-deg", "100", "--out", corrected], capsys)
    assert code == 0, err
    out = tmp_path / "t.csv"
    code, stdout, err = run(["summarize", corrected, "-o", out, "--inputs", src, "--salt", "k"],
                            capsys)
    assert code == 0, err
    for p in (out, tmp_path / "t_ratios.csv", tmp_path / "t.csv.provenance.json"):
        assert "Tim" not in p.read_text(encoding="utf-8")
    assert "Tim" not in stdout + err
    df = pd.read_csv(out)
    assert set(df["side"]) == {"left", "right"} and df["subject"].nunique() == 1
    assert set(df["joint"]) == {"knee"}
    r = pd.read_csv(tmp_path / "t_ratios.csv")
    assert set(zip(r["measure"], r["side"])) == {("hq_conventional", "left"),
                                                 ("hq_conventional", "right")}
    code, _, err = run(["summarize", corrected, "-o", out, "--side", "x=up"], capsys)
    assert code == 2 and "--side" in err


@given(who=st.sampled_from(["Doe", "A B", "van der Berg"]), side=st.sampled_from(["Left", "Right"]),
       speed=st.integers(30, 300), reps=st.integers(1, 20))
def test_side_from_export_names(who, side, speed, reps):
    from isocorrect.study.peaks import facts_from_name

    name = f"{who} 10_59_09 AM {speed} {reps} {side} 1.csv"
    assert facts_from_name(name)["side"] == side.lower()
    assert facts_from_name(f"knee {speed}dps {side.lower()}.csv")["side"] == side.lower()
    assert facts_from_name(f"CTM{speed}.CTM")["side"] is None
