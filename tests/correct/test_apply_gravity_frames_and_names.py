"""Gravity semantics of files that are not gravity-corrected, gravity defaults that say
what they assumed, angles in the file's own frame, what the bounds cover, personal
file-name prefixes, batch output folders and option conflicts.

Truth comes from simulations with known parameters and from formulas written out here
(docs/physics.md §1–2), and from the real exports' own columns."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_file, correct_session, load_session

from isocorrect.correct.settings import ApplySettings
from isocorrect.io.session import session_from_frame
from isocorrect.io.write import file_sha256, read_provenance
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session
from _cli import run

G = 9.80665
OFFSET = dict(E=0.08, phi_deg=100.0, arm_length_m=0.4)
LIMB = dict(limb_mass_kg=4.5, limb_com_m=0.22)


def _v_beta(alpha_rad, E, phi_deg):
    """V and β written out from docs/physics.md §1 (independent of isocorrect.physics.geometry)."""
    phi = math.radians(phi_deg)
    q = 1 - 2 * E * np.cos(alpha_rad - phi) + E * E
    v = (1 - E * np.cos(alpha_rad - phi)) / q
    beta = np.arctan2(np.sin(alpha_rad) - E * np.sin(phi), np.cos(alpha_rad) - E * np.cos(phi))
    return v, beta


def _machine_table(E, phi_deg, m, l_g, step_deg=0.05):
    """The machine's passive weighing at every angle, offset present: −V m g l_G cos β."""
    ang = np.arange(-180.0, 180.0, step_deg)
    v, beta = _v_beta(np.deg2rad(ang), E, phi_deg)
    return ang, -v * m * G * l_g * np.cos(beta)


def _uncorrected_session(protocol="isokinetic"):
    """A reading that is NOT gravity-corrected (R = M), with the machine's table in the file."""
    truth = Model("offset+gravity", gravity_model="none", **OFFSET, **LIMB)
    df = simulate_session(truth, SimulationSpec(protocol=protocol, speeds_dps=[60.0],
                                                torques_nm=[120.0], profile="physiological",
                                                contraction="concentric", reps=2))
    s = session_from_frame(df)
    s.gravity_corrected = False
    s.gravity_table = _machine_table(OFFSET["E"], OFFSET["phi_deg"], LIMB["limb_mass_kg"],
                                     LIMB["limb_com_m"])
    return s, df


# -- P1-1: --gravity table on a file that is not gravity-corrected removes the table ---------

@pytest.mark.parametrize("gravity", ["table", None])
def test_table_of_an_uncorrected_file_is_removed_without_a_limb_mass(gravity):
    s, df = _uncorrected_session()
    settings = ApplySettings(params=dict(OFFSET), gravity=gravity, noise_nm=0.0)
    model = settings.model_for(s)  # no limb mass given: must not be required
    _, notes, _ = settings.gravity_for(s)
    res = correct_session(s, model, settings.uncertainty(model), notes=notes)
    c = res.columns["torque_corrected_nm"]
    np.testing.assert_allclose(c, df["reference_torque_nm"], atol=2e-3)
    # C = (R − G_table)/V, written out
    v, beta = _v_beta(s.alpha_rad, OFFSET["E"], OFFSET["phi_deg"])
    g_tab = np.interp(s.alpha_rad / np.pi * 180, *s.gravity_table)
    np.testing.assert_allclose(c, (s.torque_nm - g_tab) / v, atol=1e-9)
    # the gravity part is the limb weight that was in the reading: m g l_G cos β
    np.testing.assert_allclose(res.columns["gravity_residual_nm"],
                               LIMB["limb_mass_kg"] * G * LIMB["limb_com_m"] * np.cos(beta),
                               atol=2e-3)
    assert res.summary["gravity_model"] == "table_in_reading"
    assert any("removed from the reading" in n for n in res.summary["notes"])
    assert not res.summary["warnings"]


def test_table_of_an_uncorrected_file_ignores_a_given_limb_mass():
    s, df = _uncorrected_session()
    settings = ApplySettings(params=dict(OFFSET, limb_mass_kg=9.0, limb_com_m=0.3),
                             sd={"limb_mass_kg": 1.0}, gravity="table", noise_nm=0.0)
    model = settings.model_for(s)
    res = correct_session(s, model, settings.uncertainty(model))
    np.testing.assert_allclose(res.columns["torque_corrected_nm"], df["reference_torque_nm"],
                               atol=2e-3)


def test_table_of_a_corrected_file_keeps_its_meaning():
    """A file the machine corrected with its table: R = M − G_table, limb modelled."""
    ang = np.arange(-180.0, 180.0, 0.05)
    table = (ang, -3.5 * np.cos(np.deg2rad(ang)) * 1.02)  # a weighing, slightly off
    truth = Model("offset+gravity", gravity_model="table", gravity_table=table, **OFFSET, **LIMB)
    df = simulate_session(truth, SimulationSpec(protocol="isokinetic", speeds_dps=[60.0],
                                                torques_nm=[120.0], reps=1))
    s = session_from_frame(df)
    s.gravity_corrected, s.gravity_table = True, table
    settings = ApplySettings(params=dict(OFFSET, **LIMB), gravity="table", noise_nm=0.0)
    model = settings.model_for(s)
    assert model.params["gravity_model"] == "table"
    res = correct_session(s, model, settings.uncertainty(model))
    np.testing.assert_allclose(res.columns["torque_corrected_nm"], df["reference_torque_nm"],
                               atol=1e-9)


def test_real_ctm387_passive_phase_with_the_table_removed(real_data):
    """CTM387: a passive 30 °/s sweep (C ≈ 0). With the table removed the corrected torque
    must be near (R − G_table)/V (RMS ≈ 8 N·m), not the doubled weight (≈ 20 N·m)."""
    from isocorrect.physics.effects.gravity import table_torque

    f = real_data / "contrex" / "CTM387.CTM"
    settings = ApplySettings(params=dict(E=0.05, phi_deg=90.0, arm_length_m=0.4),
                             gravity="table", noise_nm=0.3)
    res = correct_file(f, settings)
    s = load_session(f)
    vel = np.degrees(s.alpha_dot_rad_s)
    passive = (vel > 25) & (vel < 35)
    assert passive.sum() > 1000
    c = res.columns["torque_corrected_nm"]
    v, _ = _v_beta(s.alpha_rad, 0.05, 90.0)
    expect = (s.torque_nm - table_torque(s.gravity_table, s.alpha_rad)) / v
    np.testing.assert_allclose(c, expect, atol=1e-9)
    rms = float(np.sqrt(np.mean(c[passive] ** 2)))
    raw_minus_table = float(np.sqrt(np.mean(
        (s.torque_nm - table_torque(s.gravity_table, s.alpha_rad))[passive] ** 2)))
    assert rms < 10.0 and abs(rms - raw_minus_table) < 1.0, (rms, raw_minus_table)
    assert res.summary["gravity_model"] == "table_in_reading"


def test_real_contrex_cli_table_without_limb_mass(real_data, capsys):
    f = real_data / "contrex" / "CTM380.CTM"
    code, out, err = run(["apply", f, "--offset-cm", "2", "--arm-length-cm", "40", "--phi-deg",
                          "100", "--gravity", "table", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["gravity_model"] == "table_in_reading"
    assert "limb_mass_kg" not in doc["model"]["params"] or \
        doc["model"]["params"]["limb_mass_kg"] == 0
    assert "table removed from the reading" in err


# -- P1-2: gravity defaults say what they assumed -----------------------------------------

def test_uncorrected_file_without_table_or_mass_warns_that_the_weight_stays(tmp_path):
    s, _ = _uncorrected_session()
    s.gravity_table = None
    settings = ApplySettings(params=dict(OFFSET), noise_nm=0.0)
    res = correct_session(s, settings.model_for(s), settings.uncertainty())
    (w,) = [w for w in res.summary["warnings"] if "weight stays" in w]
    assert w.endswith("give `limb_mass_kg` and `limb_com_cm` (or `body_mass_kg`)")  # keywords
    assert w in res.provenance["warnings"]
    # with the limb given, the weight is added back and nothing is said
    settings = ApplySettings(params=dict(OFFSET, **LIMB), noise_nm=0.0)
    res = correct_session(s, settings.model_for(s), settings.uncertainty())
    assert not [w for w in res.summary["warnings"] if "weight" in w]


def test_unknown_gravity_status_warns_when_assumed_and_not_when_stated():
    truth = Model("offset+gravity", **OFFSET, **LIMB)  # a perfect weighing, in truth
    df = simulate_session(truth, SimulationSpec(protocol="isokinetic", speeds_dps=[60.0],
                                                torques_nm=[120.0], reps=1))
    s = session_from_frame(df)
    s.gravity_corrected = None  # Cybex/HUMAC: the export does not say
    settings = ApplySettings(params=dict(OFFSET, **LIMB), noise_nm=0.0)
    g, notes, warns = settings.gravity_for(s)
    assert g == "perfect" and len(warns) == 1 and "does not say" in warns[0]
    stated = ApplySettings(params=dict(OFFSET, **LIMB), gravity="perfect", noise_nm=0.0)
    assert stated.gravity_for(s)[2] == []


def test_real_cybex_default_gravity_warns_on_screen_and_in_outputs(real_data, tmp_path, capsys):
    f = real_data / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    out = tmp_path / "o"
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--limb-mass-kg",
                             "4.5", "--limb-com-cm", "20", "--out", f"{out}/"], capsys)
    assert code == 0, err
    assert "warning: the file does not say whether the ergometer removed" in stdout + err
    prov = read_provenance(next(out.glob("*_corrected.csv")))
    assert any("does not say" in w for w in prov["warnings"])


def test_real_contrex_default_removes_its_table_and_says_so(real_data, capsys):
    f = real_data / "contrex" / "CTM389.CTM"
    code, out, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["gravity_model"] == "table_in_reading"
    assert any("removed from the reading" in n for n in doc["notes"])
    assert doc["max_gravity_residual_nm"] > 10  # the limb weight is taken out, not left in


# -- P1-6: angles also in the file's own frame ----------------------------------------------

def test_angles_in_the_file_frame_follow_the_frame_formula():
    s, _ = _uncorrected_session()
    s.frame = {"name": "elbow-like", "sign": -1.0, "zero_deg": 90.0}
    settings = ApplySettings(params=dict(OFFSET, **LIMB), noise_nm=0.0)
    res = correct_session(s, settings.model_for(s), settings.uncertainty())
    c = res.columns
    np.testing.assert_allclose(c["angle_file_deg"], -np.degrees(s.alpha_rad) + 90.0, atol=1e-12)
    np.testing.assert_allclose(c["limb_angle_file_deg"], -c["limb_angle_deg"] + 90.0, atol=1e-12)
    r = res.rep_columns
    assert len(r["movement"]) > 0
    np.testing.assert_allclose(r["angle_of_peak_limb_file_deg"],
                               -r["angle_of_peak_limb_deg"] + 90.0)
    np.testing.assert_allclose(r["angle_of_peak_raw_file_deg"], -r["angle_of_peak_raw_deg"] + 90.0)
    keys = list(r)
    assert keys.index("angle_of_peak_limb_file_deg") == keys.index("angle_of_peak_limb_deg") + 1


def test_real_cybex_angle_file_deg_is_the_exported_position(real_data, tmp_path, capsys):
    import pandas as pd

    f = real_data / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    out = tmp_path / "o"
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--gravity",
                             "perfect", "--out", f"{out}/"], capsys)
    assert code == 0, err
    raw = pd.read_csv(f)
    pos = raw[[c for c in raw.columns if c.startswith("Position")][0]].to_numpy(float)
    got = pd.read_csv(next(out.glob("*_corrected.csv")), comment="#")
    # the reader may drop the final all-zero row: compare the common start
    n = len(got)
    np.testing.assert_allclose(got["angle_file_deg"].to_numpy(), pos[:n], atol=1e-6)
    reps = pd.read_csv(next(out.glob("*_reps.csv")), comment="#")
    # knee flexion in the file: the angle of peak is positive there, negative in the model frame
    assert (reps["angle_of_peak_limb_file_deg"] > 0).all()
    assert (reps["angle_of_peak_limb_deg"] < 0).all()
    # the terminal gives the knee's one convention; the file's angle stays in the tables
    assert "angle of peak β as knee flexion (0 = full extension, flexion positive)" in stdout
    np.testing.assert_allclose(reps["angle_of_peak_joint_deg"], reps["angle_of_peak_limb_file_deg"],
                               atol=1e-9)  # Cybex counts flexion already


# -- P2-7: what the bounds cover -------------------------------------------------------------

def test_bounds_scope_says_when_E_and_phi_are_taken_as_exact():
    s, _ = _uncorrected_session()
    settings = ApplySettings(params=dict(OFFSET, **LIMB), noise_nm=0.3)
    res = correct_session(s, settings.model_for(s), settings.uncertainty())
    scope = res.summary["bounds_scope"]
    assert scope.startswith("bounds: sensor noise only") and "E and φ taken as exact" in scope
    assert res.provenance["bounds_scope"] == scope
    settings = ApplySettings(params=dict(OFFSET, **LIMB), sd={"E": 0.01, "phi_deg": 5.0},
                             noise_nm=0.3)
    scope = correct_session(s, settings.model_for(s), settings.uncertainty()).summary[
        "bounds_scope"]
    assert "exact" not in scope and "E" in scope and "φ" in scope
    settings = ApplySettings(params=dict(OFFSET, **LIMB), sd={"E": 0.01}, noise_nm=0.3)
    scope = correct_session(s, settings.model_for(s), settings.uncertainty()).summary[
        "bounds_scope"]
    assert "φ taken as exact" in scope and "E and" not in scope


def test_bounds_scope_printed(real_data, capsys):
    f = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    code, stdout, err = run(["apply", f, "--offset-cm", "3", "--arm-length-cm", "40",
                             "--phi-deg", "100", "--gravity", "perfect"], capsys)
    assert code == 0, err
    assert "bounds: sensor noise only; E and φ taken as exact" in stdout


# -- P3-10: no personal prefix of a Cybex file name in the outputs ---------------------------

class _FakeSession:
    from isocorrect.io.session import Session
    public_name = Session.public_name

    def __init__(self, name, dialect):
        self.source = Path("/clinic") / name
        self.dialect = dialect


def test_public_input_name_drops_the_subject_prefix_of_cybex_names():
    from isocorrect.correct.result import public_input_name

    name = "Doe Jane 10_59_09 AM 60 5 Left 1.csv"
    assert public_input_name(_FakeSession(name, "cybex-16col")) == "… 10_59_09 AM 60 5 Left 1.csv"
    assert public_input_name(_FakeSession(name, "cybex-16col"), include_personal=True) == name
    assert public_input_name(_FakeSession("10_59_09 AM 60 5 Left 1.csv", "cybex-5col")) == \
        "10_59_09 AM 60 5 Left 1.csv"
    assert public_input_name(_FakeSession("Doe knee.csv", "plain")) == "Doe knee.csv"


def test_real_tim_file_name_prefix_not_in_summary_or_provenance(real_data, tmp_path, capsys):
    f = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    out = tmp_path / "o"
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--gravity",
                             "perfect", "--json", "--out", f"{out}/"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["input"] == "… 10_59_09 AM 60 5 Left 1.csv"  # marked as shortened
    assert doc["provenance"]["inputs"] == {"… 10_59_09 AM 60 5 Left 1.csv": file_sha256(f)}
    for p in out.glob("*.csv"):
        assert "Tim" not in json.dumps(read_provenance(p))
    assert "Tim" not in json.dumps({k: v for k, v in doc.items() if k != "outputs"})
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--gravity",
                             "perfect", "--json", "--show-personal"], capsys)
    assert code == 0, err
    assert json.loads(stdout)["input"] == f.name


# -- P3-11: a batch never writes among its inputs -------------------------------------------

@pytest.fixture()
def folder(tmp_path) -> Path:
    from isocorrect.physics.simulation import simulate

    root = tmp_path / "clinic"
    root.mkdir()
    for i in range(2):
        df = simulate("offset", params=dict(E=0.05, phi_deg=90), speeds_dps=[60.0],
                      torques_nm=[100.0], reps=1, noise_nm=0.3, seed=i)
        df.to_csv(root / f"s{i}.csv", index=False)
    return root


OPTS = ["--E", "0.05", "--phi-deg", "90", "--gravity", "perfect", "--noise-nm", "0.3"]


def test_batch_out_equal_to_the_input_folder_is_refused(folder, capsys):
    before = sorted(p.name for p in folder.iterdir())
    code, _, err = run(["apply", folder, *OPTS, "--out", folder], capsys)
    assert code == 2 and "input folder" in err, err
    code, _, err = run(["apply", folder / "s0.csv", folder / "s1.csv", *OPTS, "--out",
                        f"{folder}/"], capsys)
    assert code == 2 and "input folder" in err, err
    assert sorted(p.name for p in folder.iterdir()) == before


def test_batch_out_in_a_sub_folder_is_fine_and_not_rediscovered(folder, capsys):
    out = folder / "corrected"
    for _ in range(2):
        code, stdout, err = run(["apply", folder, *OPTS, "--out", out, "--json", "--force"],
                                capsys)
        assert code == 0, err
        doc = json.loads(stdout)
        assert doc["counts"]["ok"] == 2 and len(doc["files"]) == 2


# -- P4-13: the calibration's frame does not block another file frame ------------------------

def test_calibration_frame_differs_from_angle_frame_is_a_note(folder, tmp_path, capsys):
    from isocorrect.calibrate.schema import Calibration

    cal = Calibration(E=0.05, phi_deg=90.0, cov=np.diag([1e-4, 4.0]), arm_length_m=0.4,
                      angle_frame="knee", method="reference")
    path = tmp_path / "rig.toml"
    cal.write(path)
    code, stdout, err = run(["apply", folder / "s0.csv", "--calibration", path, "--angle-frame",
                             "model", "--gravity", "perfect", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert any("φ is in the model frame either way" in n for n in doc["notes"])
    assert doc["model"]["params"]["phi_deg"] == pytest.approx(90.0)


# -- P4-14: --set cannot override a dedicated option; errors name the model asked for ---------

@pytest.mark.parametrize("pair,option", [("E=0.2", "--E"), ("phi_deg=10", "--phi-deg"),
                                         ("gravity_model=none", "--gravity"),
                                         ("limb_mass_kg=3", "--limb-mass-kg"),
                                         ("arm_length_m=0.3", "--arm-length-cm")])
def test_set_refuses_parameters_with_their_own_option(folder, capsys, pair, option):
    code, _, err = run(["apply", folder / "s0.csv", *OPTS, "--set", pair], capsys)
    assert code == 2 and option in err and "own option" in err, err


def test_errors_name_the_model_without_gravity_when_none_was_asked(folder, capsys):
    code, _, err = run(["apply", folder / "s0.csv", "--E", "0.05", "--phi-deg", "90",
                        "--set", "strap_k_n_per_m=500"], capsys)
    assert code == 2 and "(offset)" in err and "gravity" not in err, err
