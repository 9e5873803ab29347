"""Batches: clinic folders, mirrored trees, workers, resume, isolated failures."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from isocorrect.batch import discover, plan
from isocorrect.io.write import file_sha256
from _cli import run

OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--limb-mass-kg", "4.5",
        "--limb-com-cm", "20", "--noise-nm", "0.5"]


@pytest.fixture()
def clinic(tmp_path) -> Path:
    from isocorrect.physics.simulation import simulate

    root = tmp_path / "clinic"
    names = ["Patient A/left knee.csv", "Patient A/right knee.csv", "Ström Åsa/séance 1.csv",
             "plain.csv"]
    for i, name in enumerate(names):
        p = root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        df = simulate("offset+gravity", params=dict(E=0.075, phi_deg=100, limb_mass_kg=4.5,
                                                     limb_com_m=0.2),
                      speeds_dps=[60.0 + 30 * i], torques_nm=[120.0], reps=2, noise_nm=0.5,
                      profile="physiological", contraction="concentric", seed=i)
        df.to_csv(p, index=False)
    (root / "Ström Åsa" / "notes.md").write_text("not a session")
    (root / "Patient A" / "broken.csv").write_bytes(b"")
    return root


def test_discover_and_plan_mirror_the_tree(clinic, tmp_path):
    files = discover(clinic)
    rel = sorted(str(f.relative_to(clinic)) for f in files)
    assert rel == ["Patient A/broken.csv", "Patient A/left knee.csv", "Patient A/right knee.csv",
                   "Ström Åsa/séance 1.csv", "plain.csv"]
    jobs = plan(files, tmp_path / "out", root=clinic)
    outs = {j.label: j.output.relative_to(tmp_path / "out") for j in jobs}
    assert outs["Ström Åsa/séance 1.csv"] == Path("Ström Åsa/séance 1_corrected.csv")
    assert discover(clinic, ["*knee.csv"]) == [clinic / "Patient A/left knee.csv",
                                              clinic / "Patient A/right knee.csv"]


def _hashes(root: Path):
    return {p: file_sha256(p) for p in root.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_batch_with_a_broken_file_then_resume(clinic, tmp_path, capsys):
    before = _hashes(clinic)
    out = tmp_path / "out"
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--workers", "2", "--json"],
                            capsys)
    assert code == 1, err  # one file failed
    doc = json.loads(stdout)
    assert doc["counts"] == {"ok": 4, "skipped": 0, "failed": 1}
    failed = [f for f in doc["files"] if f["status"] == "failed"]
    assert failed[0]["file"] == "Patient A/broken.csv" and "empty" in failed[0]["reason"]
    assert "broken.csv" in err and "failed" in err  # the summary table
    for rel in ("Patient A/left knee_corrected.csv", "Patient A/right knee_corrected_reps.csv",
                "Ström Åsa/séance 1_corrected.csv", "plain_corrected.csv"):
        assert (out / rel).exists(), rel
    assert not (out / "Patient A" / "broken_corrected.csv").exists()
    assert not list(out.rglob("*.tmp"))
    assert _hashes(clinic) == before  # inputs untouched

    # resume: finished files are skipped, the broken one is retried
    stamp = (out / "plain_corrected.csv").stat().st_mtime_ns
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    doc = json.loads(stdout)
    assert code == 1 and doc["counts"] == {"ok": 0, "skipped": 4, "failed": 1}
    assert (out / "plain_corrected.csv").stat().st_mtime_ns == stamp
    # a newer input is redone; --force redoes everything
    src = clinic / "plain.csv"
    t = time.time() + 5
    os.utime(src, (t, t))
    code, stdout, _ = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    assert json.loads(stdout)["counts"]["ok"] == 1
    (clinic / "Patient A" / "broken.csv").unlink()
    code, stdout, _ = run(["apply", clinic, *OPTS, "--out", out, "--json", "--force"], capsys)
    assert code == 0 and json.loads(stdout)["counts"] == {"ok": 4, "skipped": 0, "failed": 0}


def test_one_and_two_workers_give_the_same_numbers(clinic, tmp_path, capsys):
    (clinic / "Patient A" / "broken.csv").unlink()
    import pandas as pd

    res = {}
    for w in (1, 2):
        out = tmp_path / f"o{w}"
        code, _, err = run(["apply", clinic, *OPTS, "--out", out, "--workers", w], capsys)
        assert code == 0, err
        res[w] = {p.relative_to(out): pd.read_csv(p, comment="#")
                  for p in sorted(out.rglob("*.csv"))}
    assert res[1].keys() == res[2].keys() and len(res[1]) == 8
    for k in res[1]:
        pd.testing.assert_frame_equal(res[1][k], res[2][k])


def test_several_files_and_a_usage_error(clinic, tmp_path, capsys):
    a = clinic / "Patient A" / "left knee.csv"
    b = clinic / "plain.csv"
    code, _, err = run(["apply", a, b, *OPTS], capsys)
    assert code == 2 and "--out" in err  # several inputs need a folder
    code, stdout, err = run(["apply", a, b, *OPTS, "--out", tmp_path / "x", "--json"], capsys)
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "x").glob("*_corrected.csv")) == [
        "left knee_corrected.csv", "plain_corrected.csv"]
    code, _, err = run(["apply", clinic, *OPTS, "--out", tmp_path / "y", "--workers", "0"],
                       capsys)
    assert code == 2 and err.startswith("error:")


def test_output_folder_inside_the_input_tree_is_not_rescanned(clinic, capsys):
    (clinic / "Patient A" / "broken.csv").unlink()
    out = clinic / "corrected"
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    assert code == 0, err
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    assert json.loads(stdout)["counts"] == {"ok": 0, "skipped": 4, "failed": 0}
