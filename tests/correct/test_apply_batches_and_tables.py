"""``isocorrect apply``: batches that redo files when the settings change, names and
warnings in the batch summary, a per-repetition table that fits any width without cutting
a number, the gravity models the command line accepts, the gravity model recorded, a
closed stdout, and a missing output folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from isocorrect.io.write import file_sha256, read_provenance
from _cli import run

OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--noise-nm", "0.5"]
CYBEX_NAME = "Doe Jane 10_59_09 AM 60 5 Left 1.csv"
PUBLIC_NAME = "10_59_09 AM 60 5 Left 1.csv"
SHOWN_NAME = "… " + PUBLIC_NAME  # printed and recorded: marked as shortened


def _session_df(seed=0, speed=60.0):
    from isocorrect.physics.simulation import simulate

    return simulate("offset", params=dict(E=0.075, phi_deg=100), speeds_dps=[speed],
                    torques_nm=[120.0], reps=2, noise_nm=0.5, profile="physiological",
                    contraction="concentric", seed=seed)


@pytest.fixture()
def clinic(tmp_path) -> Path:
    """Two plain tables (no provenance line: the files do not say whether gravity was
    removed, so each correction warns), one named like a Cybex export."""
    root = tmp_path / "clinic"
    (root / "P1").mkdir(parents=True)
    _session_df(0).to_csv(root / "P1" / "knee.csv", index=False)
    _session_df(1, 90.0).to_csv(root / "P1" / CYBEX_NAME, index=False)
    return root


# -- a batch redoes files whose outputs were made with other settings -----------------------

def test_batch_redoes_files_when_the_settings_change(clinic, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # the summary table's reason cell on one line
    out = tmp_path / "out"
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    assert code == 0, err
    assert json.loads(stdout)["counts"] == {"ok": 2, "skipped": 0, "failed": 0}
    sample = out / "P1" / "knee_corrected.csv"
    assert read_provenance(sample)["model"]["params"]["phi_deg"] == 100.0

    # the same command again: current, skipped
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    assert json.loads(stdout)["counts"] == {"ok": 0, "skipped": 2, "failed": 0}

    # other parameters: every file redone, and the reason names what changed
    new = ["--offset-cm", "5", "--arm-length-cm", "40", "--phi-deg", "60", "--noise-nm", "0.5"]
    code, stdout, err = run(["apply", clinic, *new, "--out", out, "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["counts"] == {"ok": 2, "skipped": 0, "failed": 0}
    for f in doc["files"]:
        assert "settings changed" in f["reason"] and "phi_deg" in f["reason"], f
    prov = read_provenance(sample)
    assert prov["model"]["params"]["phi_deg"] == 60.0
    assert prov["model"]["params"]["E"] == pytest.approx(0.05 / 0.40)
    assert read_provenance(sample.with_name("knee_corrected_reps.csv"))["model"]["params"][
        "phi_deg"] == 60.0
    assert "settings changed" in err  # said on screen too

    # only an SD or the noise changes: still redone
    code, stdout, _ = run(["apply", clinic, *new[:-1], "0.7", "--out", out, "--json"], capsys)
    assert json.loads(stdout)["counts"]["ok"] == 2
    code, stdout, _ = run(["apply", clinic, *new[:-2], "--noise-nm", "0.7", "--phi-sd-deg", "3",
                           "--out", out, "--json"], capsys)
    doc = json.loads(stdout)
    assert doc["counts"]["ok"] == 2 and "SD of phi_deg" in doc["files"][0]["reason"]


def test_batch_redoes_a_file_whose_content_changed_with_an_old_date(clinic, tmp_path, capsys):
    out = tmp_path / "out"
    assert run(["apply", clinic, *OPTS, "--out", out], capsys)[0] == 0
    src = clinic / "P1" / "knee.csv"
    old = src.stat().st_mtime
    _session_df(7).to_csv(src, index=False)  # other numbers ...
    os.utime(src, (old - 100, old - 100))      # ... and a date older than the outputs
    code, stdout, _ = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    files = {f["file"]: f for f in json.loads(stdout)["files"]}
    assert files["P1/knee.csv"]["status"] == "ok"
    assert "input changed" in files["P1/knee.csv"]["reason"]
    assert files[f"P1/{SHOWN_NAME}"]["status"] == "skipped"
    prov = read_provenance(out / "P1" / "knee_corrected.csv")
    assert list(prov["inputs"].values()) == [file_sha256(src)]


def test_outputs_record_the_settings_and_a_calibration_hash(clinic, tmp_path, capsys):
    from isocorrect.calibrate.schema import Calibration

    cal = Calibration(E=0.05, phi_deg=90.0, cov=np.diag([1e-4, 4.0]), arm_length_m=0.4,
                      method="reference")
    path = tmp_path / "rig.toml"
    cal.write(path)
    out = tmp_path / "out"
    args = ["apply", clinic, "--calibration", path, "--noise-nm", "0.5", "--out", out, "--json"]
    assert run(args, capsys)[0] == 0
    prov = read_provenance(out / "P1" / "knee_corrected.csv")
    assert prov["calibration_sha256"] == file_sha256(path)
    assert prov["settings"]["calibration_sha256"] == file_sha256(path)
    assert prov["settings"]["noise_nm"] == 0.5 and prov["settings"]["params"]["E"] == 0.05
    # a new calibration run (other covariance, same E and φ): redone
    Calibration(E=0.05, phi_deg=90.0, cov=np.diag([4e-4, 9.0]), arm_length_m=0.4,
                method="reference").write(path)
    code, stdout, _ = run(args, capsys)
    assert json.loads(stdout)["counts"]["ok"] == 2


def test_single_file_overwrites_its_output(clinic, tmp_path, capsys):
    src = clinic / "P1" / "knee.csv"
    target = tmp_path / "one.csv"
    assert run(["apply", src, *OPTS, "--out", target], capsys)[0] == 0
    new = ["--offset-cm", "5", "--arm-length-cm", "40", "--phi-deg", "60", "--noise-nm", "0.5"]
    assert run(["apply", src, *new, "--out", target], capsys)[0] == 0
    assert read_provenance(target)["model"]["params"]["phi_deg"] == 60.0


# -- the batch summary: no subject name, and the warnings it counts -------------------------

def test_batch_table_and_json_leave_out_the_subject_prefix(clinic, tmp_path, capsys):
    (clinic / "P1" / "Roe Max 09_00_00 AM 60 5 Right 2.csv").write_bytes(b"")  # fails
    out = tmp_path / "out"
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", out, "--json"], capsys)
    assert code == 1
    doc = json.loads(stdout)
    assert sorted(f["file"] for f in doc["files"]) == sorted([
        "P1/… 09_00_00 AM 60 5 Right 2.csv", f"P1/{SHOWN_NAME}", "P1/knee.csv"])
    for who in ("Doe", "Jane", "Roe", "Max"):
        assert who not in err, err
        assert who not in json.dumps(doc["files"])
    # outputs are named after the public name too
    assert (out / "P1" / "10_59_09 AM 60 5 Left 1_corrected.csv").exists()
    assert not any("Doe" in p.name for p in out.rglob("*"))
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", tmp_path / "o2", "--json",
                             "--show-personal"], capsys)
    assert f"P1/{CYBEX_NAME}" in [f["file"] for f in json.loads(stdout)["files"]]
    assert (tmp_path / "o2" / "P1" / "Doe Jane 10_59_09 AM 60 5 Left 1_corrected.csv").exists()


def test_real_tim_batch_table_has_no_subject_name(real_data, tmp_path, capsys):
    code, stdout, err = run(["apply", real_data / "cybex", "--E", "0.05", "--phi-deg", "90",
                             "--out", tmp_path / "o", "--json"], capsys)
    assert code == 0, err
    files = [f["file"] for f in json.loads(stdout)["files"]]
    assert "… 10_59_09 AM 60 5 Left 1.csv" in files
    assert "Tim" not in err and not any("Tim" in f for f in files)


def test_batch_prints_each_files_warnings(clinic, tmp_path, capsys):
    code, stdout, err = run(["apply", clinic, *OPTS, "--out", tmp_path / "o", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    lines = [ln for ln in err.splitlines() if ln.startswith("warning: ")]
    # a warning every file has is said once; one kind (code) several files have, once with
    # their count; the others once per file
    common = set.intersection(*(set(f["warnings"]) for f in doc["files"]))
    by_code: dict = {}
    for f in doc["files"]:
        for w, c in zip(f["warnings"], f["warning_codes"]):
            if w not in common:
                by_code.setdefault(c, []).append((f["file"], w))
    expected = [f"warning: all {len(doc['files'])} corrected files: {w}" for w in sorted(common)]
    for items in by_code.values():
        files = sorted({name for name, _ in items})
        texts = {w for _, w in items}
        if len(files) == 1:
            expected += [f"warning: {items[0][0]}: {w}" for w in dict.fromkeys(w for _, w in items)]
        else:
            head = f"warning: {len(files)} files ("
            line = next(ln for ln in lines if ln.startswith(head) and items[0][1] in ln)
            assert (len(texts) == 1) == line.endswith(f"): {items[0][1]}")
            expected.append(line)
    assert expected and sorted(lines) == sorted(expected)
    assert len(lines) == len(common) + len(by_code) + sum(
        len({w for _, w in it}) - 1 for it in by_code.values() if len({n for n, _ in it}) == 1)
    # each plain table does not say whether gravity was removed: one warning each at least
    for f in doc["files"]:
        assert any("does not say whether the ergometer removed" in w for w in f["warnings"])
        assert f"{len(f['warnings'])} warning(s)" in f["reason"]


# -- the per-repetition table never cuts a number --------------------------------------------

def _cells_printed(reps, text):
    """Every number of every movement, as printed (one decimal), is in ``text`` whole."""
    for r in reps:
        for k in ("peak_torque_raw_nm", "peak_torque_nm", "peak_torque_lo_nm",
                  "peak_torque_hi_nm", "work_raw_j", "work_j", "work_lo_j", "work_hi_j",
                  "angle_of_peak_limb_file_deg"):
            assert f"{r[k]:.1f}" in text, (k, r[k])


@pytest.mark.parametrize("columns", [60, 80, 100, 120, 200])
def test_rep_table_fits_the_width_without_cutting(clinic, capsys, monkeypatch, columns):
    src = clinic / "P1" / "knee.csv"
    args = ["apply", src, "--E", "0.075", "--phi-deg", "100", "--E-sd", "0.01",
            "--phi-sd-deg", "5", "--noise-nm", "0.5"]
    code, stdout, _ = run([*args, "--json"], capsys)
    reps = json.loads(stdout)["repetitions"]
    assert len(reps) == 4
    monkeypatch.setenv("COLUMNS", str(columns))
    code, stdout, err = run(args, capsys)
    assert code == 0, err
    assert "…" not in stdout
    assert max(len(ln) for ln in stdout.splitlines()) <= columns
    _cells_printed(reps, stdout)
    if columns >= 140:  # room for every column, power included
        assert "power raw→corr W" in stdout and "motion" in stdout
        for r in reps:
            assert f"{r['power_raw_w']:.1f} → {r['power_w']:.1f}" in stdout


# -- gravity models on the command line ------------------------------------------------------

def test_cli_refuses_the_internal_gravity_model(clinic, capsys):
    code, _, err = run(["apply", clinic / "P1" / "knee.csv", *OPTS, "--gravity",
                        "table_in_reading"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "choose none, perfect, weigh or table" in err


def test_table_in_reading_refused_for_a_corrected_file():
    from isocorrect.correct.settings import ApplySettings
    from isocorrect.errors import ParameterError
    from isocorrect.io.session import session_from_frame

    s = session_from_frame(_session_df())
    ang = np.arange(-180.0, 180.0, 1.0)
    s.gravity_table = (ang, -8.0 * np.cos(np.deg2rad(ang)))
    s.gravity_corrected = True
    settings = ApplySettings(params=dict(E=0.05, phi_deg=90.0, arm_length_m=0.4),
                             gravity="table_in_reading")
    with pytest.raises(ParameterError, match="already gravity-corrected"):
        settings.model_for(s)
    s.gravity_corrected = False  # not corrected: removing the table is right
    assert settings.model_for(s).params["gravity_model"] == "table_in_reading"


def _contrex_on(real_data, tmp_path) -> Path:
    """CTM380 as if the machine had corrected gravity (``gravity 1 on``), in tmp_path."""
    raw = (real_data / "contrex" / "CTM380.CTM").read_bytes()
    assert raw.count(b"gravity\t0\toff") == 1
    p = tmp_path / "CTM380_on.CTM"
    p.write_bytes(raw.replace(b"gravity\t0\toff", b"gravity\t1\ton"))
    return p


def test_real_contrex_corrected_file_table_choices(real_data, tmp_path, capsys):
    f = _contrex_on(real_data, tmp_path)
    base = ["apply", f, "--E", "0.05", "--phi-deg", "90"]
    code, _, err = run([*base, "--gravity", "table_in_reading"], capsys)
    assert code == 2 and "choose none, perfect, weigh or table" in err
    code, stdout, err = run([*base, "--gravity", "table", "--limb-mass-kg", "4",
                             "--limb-com-cm", "20", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["gravity_model"] == "table" and doc["model"]["params"]["limb_mass_kg"] == 4.0


def test_real_contrex_uncorrected_table_says_the_limb_is_not_used(real_data, capsys):
    f = real_data / "contrex" / "CTM380.CTM"
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--gravity", "table",
                             "--limb-mass-kg", "4", "--limb-com-cm", "20", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["gravity_model"] == "table_in_reading"
    assert any("--limb-mass-kg/--limb-com-cm given are not used" in n for n in doc["notes"])
    assert float(doc["model"]["params"].get("limb_mass_kg", 0.0)) == 0.0


# -- the gravity model recorded is the one used ---------------------------------------------

@pytest.mark.parametrize("gravity", [None, "perfect"])
def test_summary_records_perfect_weighing_when_assumed(clinic, tmp_path, capsys, gravity):
    src = clinic / "P1" / "knee.csv"
    extra = [] if gravity is None else ["--gravity", gravity]
    code, stdout, err = run(["apply", src, *OPTS, *extra, "--json", "--out", f"{tmp_path}/o/"],
                            capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["gravity_model"] == "perfect"
    assert doc["provenance"]["gravity_model"] == "perfect"
    assert read_provenance(tmp_path / "o" / "knee_corrected.csv")["gravity_model"] == "perfect"
    assert "gravity perfect" in err


# -- a closed stdout ends quietly ------------------------------------------------------------

def _first_line_then_close(args, cwd) -> tuple[int, str, str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "isocorrect", *map(str, args)], cwd=cwd,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    first = p.stdout.readline().decode()
    p.stdout.close()  # like `| head -1`
    err = p.stderr.read().decode()
    return p.wait(timeout=120), first, err


@pytest.mark.slow
@pytest.mark.parametrize("which", ["simulate", "apply", "help", "table"])
def test_broken_pipe_exits_quietly(which, tmp_path):
    long = tmp_path / "long.csv"
    if which == "table":  # rich's own tables (more than a pipe's buffer): rich says exit 1
        assert subprocess.run([sys.executable, "-m", "isocorrect", "simulate", "-o", long,
                               "--reps", "400"], capture_output=True).returncode == 0
        args = ["apply", long, "--E", "0.05", "--phi-deg", "90"]
    elif which == "apply":
        assert subprocess.run([sys.executable, "-m", "isocorrect", "simulate", "-o", long,
                               "--reps", "40"], capture_output=True).returncode == 0
        args = ["--quiet", "apply", long, "--E", "0.05", "--phi-deg", "90", "-o", "-"]
    elif which == "simulate":
        args = ["simulate", "-o", "-", "--reps", "60", "--speed-dps", "30"]
    else:
        args = ["apply", "--help"]
    code, first, err = _first_line_then_close(args, tmp_path)
    assert first.strip()
    assert code == 0, err
    assert "error" not in err and "BrokenPipe" not in err and "Traceback" not in err, err


# -- a missing output folder is a usage error ------------------------------------------------

def test_missing_output_folder_is_a_usage_error(clinic, tmp_path, capsys):
    src = clinic / "P1" / "knee.csv"
    code, _, err = run(["apply", src, *OPTS, "--out", tmp_path / "nope" / "x.csv"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "does not exist" in err, err
    assert not (tmp_path / "nope").exists()
    # ending with '/' makes the folder
    code, _, err = run(["apply", src, *OPTS, "--out", f"{tmp_path / 'made'}/"], capsys)
    assert code == 0 and (tmp_path / "made" / "knee_corrected.csv").exists(), err


@pytest.mark.slow
def test_real_folder_groups_a_warning_many_files_share(real_data, tmp_path, capsys):
    """On the real CON-TREX folder, a kind of warning several sessions have is one line with
    the count of files, not one line per file; every file's own words stay in --json."""
    code, stdout, err = run(["apply", real_data / "contrex", "--E", "0.05", "--phi-deg", "90",
                             "--out", tmp_path / "o", "--json"], capsys)
    assert code == 0, err
    files = json.loads(stdout)["files"]
    lines = [ln for ln in err.splitlines() if ln.startswith("warning: ")]
    codes: dict = {}
    for f in files:
        for c in set(f.get("warning_codes", [])):
            codes[c] = codes.get(c, 0) + 1
    shared = {c: n for c, n in codes.items() if n > 1}
    assert shared  # the real folder has kinds of warnings many sessions share
    assert len(lines) == len(codes)  # one line per kind (each of these files has one of a kind)
    for n in shared.values():
        assert sum(ln.startswith(f"warning: {n} files (") for ln in lines) >= 1
