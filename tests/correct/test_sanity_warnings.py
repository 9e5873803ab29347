"""Warnings for impossible or implausible inputs: values outside the catalogue's
plausible ranges, --unit overrides that contradict the header, arm angles no
dynamometer arm reaches, --angle-frame replacing a frame the file states.

Each bad input is a warning (exit 0, the value used as given), shown on screen
and recorded in the summary and the provenance; the normal commands of the
README and every real export with its default options give none of them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from isocorrect.physics.effects.base import Parameter, implausible_values
from isocorrect.physics.model import Model
from tests._cli import run

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data" / "knee_60dps.csv"
CLINIC = ROOT / "sample_data" / "clinic"

#: Phrases of the warnings these tests are about (none may appear for normal input).
NEW_WARNINGS = ("outside the plausible", "overrides the unit written", "the arm angle spans",
                "replaces the file's own frame")

OFFSET = ["--E", "0.075", "--phi-deg", "100"]


def _new(text: str) -> list[str]:
    flat = " ".join(text.split())
    return [p for p in NEW_WARNINGS if p in flat]


def _flat(text: str) -> str:
    return " ".join(text.split())


# -- library ----------------------------------------------------------------------------

def test_implausible_values_against_stated_ranges():
    specs = {"a_m": Parameter("a_m", "m", "a length", 0.2, plausible=(0.05, 0.5)),
             "b": Parameter("b", "1", "a ratio", 0.0, plausible=(0.0, 1.0))}
    got = implausible_values(specs, {"a_m": 0.002, "b": 1.0})
    assert [(x.name, x.value, x.plausible, x.side) for x in got] == [
        ("a_m", 0.002, (0.05, 0.5), "low")]
    assert implausible_values(specs, {"a_m": 0.3, "b": 1.5}, names=["a_m"]) == []
    assert [x.side for x in implausible_values(specs, {"b": 1.5})] == ["high"]


def test_model_implausible_flags_given_values_not_defaults():
    # limb mass and inertia default to 0 (not modelled), below their plausible ranges
    assert Model("offset+gravity+inertia", E=0.05, phi_deg=90).implausible() == []
    m = Model("offset+gravity+strap", E=0.75, phi_deg=90, arm_length_m=0.4,
              limb_mass_kg=4.5, limb_com_m=0.002, strap_k_n_per_m=500.0)
    got = {x.name: x for x in m.implausible()}
    assert set(got) == {"E", "limb_com_m"}
    assert got["E"].plausible == (0.0, 0.25) and got["limb_com_m"].unit == "m"
    assert [x.name for x in m.implausible(["limb_mass_kg", "strap_k_n_per_m"])] == []


# -- apply: implausible parameter values ----------------------------------------------

@pytest.mark.parametrize("args, expected", [
    (["--offset-cm", "30", "--arm-length-cm", "40", "--phi-deg", "100"],
     ["--offset-cm 30 with --arm-length-cm 40 gives E = 0.75", "0–0.25", "(cm)"]),
    (["--E", "0.5", "--phi-deg", "100"], ["--E 0.5 gives E = 0.5", "not a percentage"]),
    (OFFSET + ["--limb-mass-kg", "45", "--limb-com-cm", "20"],
     ["--limb-mass-kg 45 is outside the plausible 0.5–15 kg"]),
    (OFFSET + ["--limb-mass-kg", "4.5", "--limb-com-cm", "0.2"],
     ["--limb-com-cm 0.2 is outside the plausible 5–50 cm", "check the units (cm)"]),
    (OFFSET + ["--arm-length-cm", "0.4"],
     ["--arm-length-cm 0.4 is outside the plausible 10–80 cm"]),
    (OFFSET + ["--effects", "strap", "--set", "strap_k_n_per_m=50000"],
     ["--set strap_k_n_per_m=50000 is outside the plausible 0–5000 N/m"]),
    (OFFSET + ["--effects", "friction", "--set", "friction_coef=2"],
     ["--set friction_coef=2 is outside the plausible 0–1.5"]),
])
def test_apply_warns_on_implausible_values(args, expected, capsys):
    code, out, err = run(["apply", SAMPLE, *args], capsys)
    assert code == 0, err
    text = _flat(out + err)
    assert "warning: " in text
    for e in expected:
        assert e in text, (e, text[-600:])


def test_implausible_value_is_used_and_recorded(tmp_path, capsys):
    target = tmp_path / "o.csv"
    code, out, err = run(["apply", SAMPLE, "--offset-cm", "30", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--out", target, "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert math.isclose(doc["model"]["params"]["E"], 0.75)  # used as given
    # the largest correction factor of the exact geometry: V ≤ 1/(1 − E) = 4
    assert doc["correction_factor_range"][1] <= 4.0 + 1e-9
    assert any("gives E = 0.75" in w for w in doc["warnings"])
    from isocorrect.io.write import read_provenance

    prov = read_provenance(target)
    assert any("gives E = 0.75" in w for w in prov["warnings"])
    reps = read_provenance(target.with_name("o_reps.csv"))
    assert any("gives E = 0.75" in w for w in reps["warnings"])


def test_hard_limit_still_an_error(capsys):
    code, _, err = run(["apply", SAMPLE, "--offset-cm", "40", "--arm-length-cm", "40",
                        "--phi-deg", "100"], capsys)
    assert code == 2 and "error:" in err and "outside the plausible" not in err


def test_body_mass_source_named(capsys):
    # a limb from the anthropometric table outside the range names --body-mass-kg
    code, out, err = run(["apply", SAMPLE, *OFFSET, "--body-mass-kg", "400",
                          "--height-cm", "175"], capsys)
    assert code == 0, err
    text = _flat(out + err)
    assert "from --body-mass-kg 400" in text and "0.5–15 kg" in text


# -- readers: --unit against the header, impossible angle ranges ----------------------

def test_unit_override_contradicting_header(capsys):
    for cmd in (["inspect", SAMPLE], ["apply", SAMPLE, *OFFSET]):
        code, out, err = run([*cmd, "--unit", "angle=rad"], capsys)
        assert code == 0, err
        text = _flat(out + err)
        assert "--unit angle=rad overrides the unit written in the header of 'angle_deg' (deg)" \
            in text
        # read as radians, the knee range −90…0 becomes −5157…0: more than a turn
        assert "the arm angle spans -5157…0°" in text


def _table(tmp_path, name, header, angle, torque=None):
    t = np.arange(angle.size) / 100.0
    torque = np.sin(t) * 50 if torque is None else torque
    p = tmp_path / name
    rows = "\n".join(f"{a:.4f},{b:.6f},{c:.4f}" for a, b, c in zip(t, angle, torque))
    p.write_text(f"{header}\n{rows}\n")
    return p


def test_torque_override_contradicting_header(tmp_path):
    from isocorrect.io.readers import read_session

    ang = np.linspace(-90, 0, 300)
    p = _table(tmp_path, "a.csv", "time_s,angle_deg,torque_nm", ang)
    s = read_session(p, units={"torque": "ft-lb"})
    assert any("`units` torque=ft·lbf overrides the unit written in the header of 'torque_nm'"
               in w and w.endswith("drop `units` torque if the header is right")
               for w in s.warnings)
    assert not _new(" ".join(read_session(p, units={"torque": "nm"}).warnings))
    # a header that states no unit: the override contradicts nothing
    q = _table(tmp_path, "b.csv", "time_s,angle_deg,torque", ang)
    assert not [w for w in read_session(q, units={"torque": "ft-lb"}).warnings
                if "overrides the unit" in w]


def test_angle_range_warnings(tmp_path):
    from isocorrect.io.readers import read_session

    knee = np.linspace(-90, 0, 300)
    ok = read_session(_table(tmp_path, "ok.csv", "time_s,angle_deg,torque_nm", knee))
    assert not _new(" ".join(ok.warnings))
    # 0.1° steps read as degrees: −900…0
    tenth = read_session(_table(tmp_path, "t.csv", "time_s,angle_deg,torque_nm", 10 * knee))
    assert any("the arm angle spans -900…0°" in w and "more than one turn" in w
               for w in tenth.warnings)
    # a narrow range far beyond a turn (a frame zero off by 400°)
    off = read_session(_table(tmp_path, "o.csv", "time_s,angle_deg,torque_nm", knee),
                       angle_frame="1,400")
    assert any("-490…-400°" in w and "beyond ±360°" in w for w in off.warnings)


def test_angle_range_on_own_layout_fast_path(tmp_path):
    # isocorrect's own column names are read by apply's own fast path
    from isocorrect.correct.pipeline import load_session

    p = _table(tmp_path, "own.csv", "time_s,angle_deg,torque_nm",
               np.degrees(np.linspace(-90, 0, 300)))  # degrees of degrees: −5157…0
    text = p.read_text().replace("time_s,angle_deg,torque_nm",
                                 "time_s,angle_deg,torque_nm,velocity_deg_s")
    lines = text.splitlines()
    p.write_text("\n".join([lines[0]] + [ln + ",0" for ln in lines[1:]]) + "\n")
    s = load_session(p)
    assert any("the arm angle spans -5157…0°" in w for w in s.warnings)


# -- --angle-frame over a frame the file states ----------------------------------------

def test_frame_override_on_simulated_file(capsys):
    code, out, err = run(["inspect", SAMPLE, "--angle-frame", "knee"], capsys)
    assert code == 0, err
    assert "--angle-frame knee (α = −angle) replaces the file's own frame model" in _flat(out)
    code, out, err = run(["inspect", SAMPLE, "--angle-frame", "model"], capsys)
    assert not _new(out + err)


@pytest.mark.slow
def test_frame_override_on_contrex(real_data, capsys):
    ctm = real_data / "contrex" / "CTM380.CTM"
    for cmd in (["inspect", ctm], ["apply", ctm, "--E", "0.05", "--phi-deg", "90"]):
        code, out, err = run([*cmd, "--angle-frame", "knee"], capsys)
        assert code == 0, err
        text = _flat(out + err)
        assert "--angle-frame knee (α = −angle) replaces the file's own frame contrex-knee " \
               "(α = angle)" in text
    # the same mapping under another name changes nothing: no warning
    code, out, err = run(["inspect", ctm, "--angle-frame", "model"], capsys)
    assert code == 0 and not _new(out + err)


def test_contrex_says_it_does_not_use_column_or_unit_options(real_data, capsys):
    ctm = real_data / "contrex" / "CTM380.CTM"
    code, out, err = run(["apply", ctm, "--E", "0.05", "--phi-deg", "90", "--json",
                          "--unit", "torque=ftlb"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert any("--unit torque not used" in w for w in doc["warnings"])
    base = json.loads(run(["apply", ctm, "--E", "0.05", "--phi-deg", "90", "--json"], capsys)[1])
    assert doc["repetitions"][0]["peak_torque_raw_nm"] == base["repetitions"][0][
        "peak_torque_raw_nm"]  # N·m as the file says, whatever the option


def test_frame_given_over_an_assumed_one_is_not_warned(real_data, capsys):
    # Cybex exports do not name the joint: 'knee' is assumed, another frame replaces nothing
    csv = sorted((real_data / "cybex").glob("*.csv"))[0]
    code, out, err = run(["inspect", csv, "--angle-frame", "elbow"], capsys)
    assert code == 0, err
    assert "replaces the file's own frame" not in _flat(out + err)


# -- no false alarms ----------------------------------------------------------------------

def test_readme_commands_give_no_new_warnings(tmp_path, capsys):
    code, out, err = run(["apply", SAMPLE, "--offset-cm", "3", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--offset-sd-cm", "0.4", "--phi-sd-deg", "5",
                          "--limb-mass-kg", "4.5", "--limb-com-cm", "20"], capsys)
    assert code == 0 and not _new(out + err), _new(out + err)
    code, out, err = run(["apply", SAMPLE, "--offset-cm", "3", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--body-mass-kg", "70", "--height-cm", "175"],
                         capsys)
    assert code == 0 and not _new(out + err), _new(out + err)
    code, out, err = run(["apply", CLINIC, "--offset-cm", "3", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--limb-mass-kg", "4.5", "--limb-com-cm", "20",
                          "--out", tmp_path / "clinic"], capsys)
    assert code == 0 and not _new(out + err), _new(out + err)
    code, out, err = run(["inspect", SAMPLE], capsys)
    assert code == 0 and not _new(out + err)


@pytest.mark.slow
def test_real_exports_give_no_new_warnings(real_data, capsys):
    files = sorted(p for p in real_data.rglob("*") if p.suffix.lower() in (".ctm", ".csv"))
    assert files
    for f in files:
        for cmd in (["inspect", f], ["apply", f, "--E", "0.05", "--phi-deg", "90"]):
            code, out, err = run(cmd, capsys)
            assert code == 0, (f.name, err)
            assert not _new(out + err), (f.name, cmd[0], _new(out + err))


def test_batch_warns_per_file(tmp_path, capsys):
    code, out, err = run(["apply", CLINIC, "--offset-cm", "30", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--out", tmp_path / "o", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["files"] and all(
        any("gives E = 0.75" in w for w in f["warnings"]) for f in doc["files"])


def test_batch_says_a_warning_every_file_shares_once(tmp_path, capsys):
    code, out, err = run(["apply", CLINIC, "--offset-cm", "30", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--out", tmp_path / "o"], capsys)
    assert code == 0, err
    lines = [ln for ln in _flat(out + err).split("warning: ") if "gives E = 0.75" in ln]
    assert len(lines) == 1 and lines[0].startswith("all "), lines
