"""The calibration's warnings, notes and problems are structured messages.

estimate_offset on the bundled sample sessions and on simulated or mutated runs that trip
its checks (a narrow range, few holds, an offset indistinguishable from zero, an
implausible E, torque small against noise, a strap misfit, a sensor gain error, an
unmodelled or negative limb weight, missing samples, a gravity sweep with fast movements or
the ergometer's correction on...), calibrate_points on drawn photo points (rest only,
disagreeing photos, a mirrored photo, the wrong side, coarse clicks...) and a calibration
file read back: every entry of ``warnings``, ``notes`` and ``problems`` is a Message of the
list's kind with a code ``calibrate.*`` or ``photo.*``; each check says its own code; the
``value`` is the number its words state (in SI); a file name said before a message keeps the
message's fields; the words written to a calibration file or a record are plain text; and
an estimate keeps its messages' fields through pickling.
"""

from __future__ import annotations

import json
import math
import pickle
import re
from pathlib import Path

import numpy as np
import pytest
from _helpers_calib import TRUE, gravity_run, iso_run, session, with_limb_noise

from isocorrect.calibrate import estimate as EST
from isocorrect.calibrate import points as PT
from isocorrect.calibrate.estimate import estimate_offset
from isocorrect.calibrate.photo_page.pointsfile import photo_points, read_points_file
from isocorrect.calibrate.schema import Calibration
from isocorrect.io.readers import read_session
from isocorrect.io.session import session_from_frame
from isocorrect.messages import Message
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_data"
CODE = re.compile(r"^[a-z0-9_]+(\.[a-z0-9_]+)+$")
KINDS = {"warnings": "warning", "notes": "note", "problems": "problem"}
LIMB = dict(limb_mass_kg=4.5, limb_com_m=0.2)


def _offset(**kw):
    return Model("offset", **{**TRUE, **kw})


def _gravity_model(gm):
    return Model("offset+gravity", **TRUE, **LIMB, gravity_model=gm)


def _with_gaps(df):
    out = df.copy()
    out.loc[5:9, "torque_nm"] = np.nan
    return out


def _zero_error_sweep():
    model = Model("offset+gravity+angle_zero", **TRUE, **LIMB, gravity_model="none",
                  angle_zero_deg=3.0)
    return simulate_session(model, SimulationSpec(
        protocol="passive", range_deg=(-90.0, 0.0), speeds_dps=[10.0], reps=2, fs_hz=100.0,
        noise_nm=0.2, seed=600))


#: Scenario → (the runs, estimate_offset's options, codes it must say).
RUNS = {
    "clean": (lambda: iso_run(), {},
              {"calibrate.method_chosen", "calibrate.limb_weight_unmodelled",
               "calibrate.torque_gain_unseen"}),
    "narrow": (lambda: iso_run(range_deg=(-60, -20), n_angles=5), dict(method="reference"),
               {"calibrate.narrow_range"}),
    "too_small": (lambda: iso_run(range_deg=(-50, -40), n_angles=5), dict(method="reference"),
                  {"calibrate.range_too_small", "calibrate.e_phi_entangled"}),
    "four_holds": (lambda: iso_run(n_angles=4), dict(method="reference"),
                   {"calibrate.few_holds"}),
    "two_holds": (lambda: iso_run(n_angles=2), dict(method="reference"),
                  {"calibrate.too_few_holds", "calibrate.torque_gain_found"}),
    "no_offset": (lambda: iso_run(model=_offset(E=0.0)), dict(method="reference"),
                  {"calibrate.offset_indistinguishable_from_zero",
                   "calibrate.limb_weight_unmodelled_small"}),
    "large_E": (lambda: iso_run(model=_offset(E=0.3)), dict(method="reference"),
                {"calibrate.implausible_e"}),
    "weak_torque": (lambda: iso_run(torques_nm=[2.0], noise_nm=0.5), dict(method="reference"),
                    {"calibrate.torque_small_against_noise"}),
    "strap": (lambda: iso_run(model=Model("offset+strap", **TRUE, strap_k_n_per_m=20000.0,
                                          strap_angle_deg=-45.0)),
              dict(method="reference"),
              {"calibrate.misfit", "calibrate.residual_structure", "calibrate.e_imprecise",
               "calibrate.phi_imprecise"}),
    "gain": (lambda: iso_run(model=Model("offset+torque_gain", **TRUE, torque_gain_error=0.03),
                             seed=500), dict(method="reference"),
             {"calibrate.torque_gain_found"}),
    "long_arm": (lambda: iso_run(), dict(method="reference", arm_length_m=1.5),
                 {"calibrate.implausible_value"}),
    "gaps": (lambda: _with_gaps(iso_run()), dict(method="reference"),
             {"calibrate.missing_samples"}),
    "limb_weight": (lambda: iso_run(model=_gravity_model("perfect"), range_deg=(-100, 10),
                                    n_angles=8), dict(method="reference"),
                    {"calibrate.residual_like_limb_weight"}),
    "fit_mgl_zero": (lambda: iso_run(), dict(method="reference", fit_mgl=True),
                     {"calibrate.mgl_indistinguishable_from_zero", "calibrate.gravity_model"}),
    "fit_mgl_negative": (lambda: iso_run(model=_gravity_model("none"), range_deg=(-100, 10),
                                         n_angles=8, torques_nm=[30.0, 80.0]),
                         dict(method="reference", fit_mgl=True, gravity_model="perfect"),
                         {"calibrate.mgl_negative"}),
    "fit_mgl_entangled": (lambda: iso_run(model=_offset(phi_deg=0.0)),
                          dict(method="reference", fit_mgl=True, gravity_model="none"),
                          {"calibrate.mgl_entangled"}),
    "limb_angle": (lambda: with_limb_noise(iso_run(), 0.2),
                   dict(method="limb-angle", fit_zero=True, **LIMB),
                   {"calibrate.limb_options_unused", "calibrate.beta_zero"}),
    "sweep": (lambda: gravity_run(speeds_dps=[10.0, 120.0]),
              dict(method="gravity", **LIMB),
              {"calibrate.ramp_samples_left_out", "calibrate.fast_samples_left_out",
               "calibrate.limb_given_unused", "calibrate.angle_zero_unseen"}),
    "zero_error": (_zero_error_sweep, dict(method="gravity"), {"calibrate.angle_zero_found"}),
}


def _estimate(name):
    make, options, _ = RUNS[name]
    return estimate_offset([session(make())], **options)


@pytest.fixture(scope="module")
def estimates():
    return {name: _estimate(name) for name in RUNS}


def _messages(result, lists=("warnings", "notes", "problems")):
    return [(key, m) for key in lists for m in getattr(result, key, [])]


def _well_formed(result, lists=("warnings", "notes", "problems")):
    for key, m in _messages(result, lists):
        assert isinstance(m, Message), (key, m)
        assert m.kind == KINDS[key], (key, m)
        assert CODE.match(m.code) and m.code.split(".")[0] in ("calibrate", "photo"), m.code
        assert m.params == tuple(dict.fromkeys(re.findall(r"`(\w+)`", m))), m


def _one(result, code):
    found = [m for _, m in _messages(result) if m.code == code]
    assert len(found) == 1, (code, [m.code for _, m in _messages(result)])
    return found[0]


def _number(pattern, text):
    return float(re.search(pattern, text).group(1))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RUNS))
def test_each_check_says_its_code(estimates, name):
    est = estimates[name]
    _well_formed(est)
    codes = {m.code for _, m in _messages(est)}
    assert RUNS[name][2] <= codes, (name, sorted(codes))


def test_codes_have_one_kind(estimates):
    kinds: dict[str, set] = {}
    for est in estimates.values():
        for _, m in _messages(est):
            kinds.setdefault(m.code, set()).add(m.kind)
    assert all(len(k) == 1 for k in kinds.values()), kinds
    assert len(kinds) >= 30


def test_values_are_what_the_words_say(estimates):
    m = _one(estimates["narrow"], "calibrate.narrow_range")
    assert round(math.degrees(m.value)) == _number(r"\((\d+)°\)", m)
    assert _one(estimates["four_holds"], "calibrate.few_holds").value == 4
    assert _one(estimates["two_holds"], "calibrate.too_few_holds").value == 2
    assert _one(estimates["gaps"], "calibrate.missing_samples").value == 5
    m = _one(estimates["large_E"], "calibrate.implausible_e")
    assert m.value == pytest.approx(_number(r"E = ([\d.]+)", m), abs=5e-4)
    m = _one(estimates["strap"], "calibrate.misfit")
    assert m.value == pytest.approx(_number(r"residual RMS ([\d.]+) N·m", m), rel=5e-3)
    m = _one(estimates["long_arm"], "calibrate.implausible_value")
    assert m.value == 1.5 and m.params == ("arm_length_m",)
    m = _one(estimates["fit_mgl_negative"], "calibrate.mgl_negative")
    assert m.value == pytest.approx(_number(r"m·g·l_G = (-[\d.]+) N·m", m), abs=5e-3) and m.value < 0
    assert m.params == ("gravity_model",)
    m = _one(estimates["no_offset"], "calibrate.offset_indistinguishable_from_zero")
    assert m.value == pytest.approx(_number(r"E < ([\d.]+)", m), abs=5e-5)
    m = _one(estimates["gain"], "calibrate.torque_gain_found")
    assert 100 * m.value == pytest.approx(_number(r"ε = ([+-][\d.]+) %", m), abs=0.05)
    assert 0.015 < m.value < 0.045
    m = _one(estimates["zero_error"], "calibrate.angle_zero_found")
    assert math.degrees(m.value) == pytest.approx(_number(r"δ = ([+-][\d.]+)°", m), abs=0.05)
    assert _one(estimates["clean"], "calibrate.method_chosen").value == "reference"
    assert _one(estimates["fit_mgl_zero"], "calibrate.gravity_model").value == "perfect"
    m = _one(estimates["sweep"], "calibrate.fast_samples_left_out")
    assert m.value == _number(r"gravity: (\d+) samples faster", m) > 0


def test_the_words_are_unchanged(estimates):
    assert _one(estimates["limb_angle"], "calibrate.limb_options_unused") == (
        "limb-angle: the limb's weight does not enter the fit (β follows from the geometry "
        "alone); the limb options are not used")
    assert _one(estimates["clean"], "calibrate.method_chosen") == (
        "method: reference (auto: every run has a reference torque column)")
    m = _one(estimates["two_holds"], "calibrate.too_few_holds")
    assert re.fullmatch(r"only 2 hold angles \(-?\d+°, -?\d+°\): too few angles to pin E and φ "
                        r"and check the fit; record holds at ≥ 5 angles spread over ≥ 60°", m)


def test_a_sessions_name_before_its_warning_keeps_the_fields():
    s = session_from_frame(gravity_run(), source="sweep.csv", dialect="biodex")
    est = estimate_offset([s], method="gravity")
    _well_formed(est)
    m = _one(est, "calibrate.gravity_correction_on")
    assert m == ("sweep.csv: the file says the ergometer's gravity correction was on; the "
                 "gravity method needs it off")
    assert m.kind == "warning"


def test_failed_bootstrap_refits_warn(monkeypatch):
    real = EST._bootstrap

    def few(*args, **kwargs):
        cov, draws, blocks = real(*args, **kwargs)
        return cov, draws[:3], blocks

    monkeypatch.setattr(EST, "_bootstrap", few)
    est = estimate_offset([session(iso_run())], method="reference", uncertainty="bootstrap",
                          n_boot=20)
    _well_formed(est)
    m = _one(est, "calibrate.bootstrap_refits_failed")
    assert m.value == 3 and m.startswith("only 3 of 20 bootstrap refits")


def test_the_sample_sessions():
    runs = [read_session(SAMPLES / "clinic" / "Patient 02" / "knee isometric right.csv"),
            read_session(SAMPLES / "knee_60dps.csv")]
    holds = estimate_offset(runs[:1])
    _well_formed(holds)
    assert _one(holds, "calibrate.few_holds").value == 4  # holds at 4 angles (README)
    assert _one(holds, "calibrate.method_chosen").value == "reference"
    both = estimate_offset(runs, method="reference", **LIMB)
    _well_formed(both)
    assert _one(both, "calibrate.gravity_model").value == "perfect"


def test_messages_survive_pickling_and_records_are_words(estimates):
    for name in ("strap", "fit_mgl_negative", "sweep", "two_holds"):
        est = estimates[name]
        back = pickle.loads(pickle.dumps(est))
        for key in KINDS:
            a, b = getattr(est, key), getattr(back, key)
            assert [m.to_dict() for m in a] == [m.to_dict() for m in b]
            assert all(isinstance(m, Message) for m in b)
        rec = json.loads(json.dumps(est.to_dict()))
        assert rec["warnings"] == [str(m) for m in est.warnings]
        doc = est.to_calibration().to_dict()
        assert all(type(w) is str for w in doc["warnings"])
        assert doc["warnings"] == [*map(str, est.problems), *map(str, est.warnings)]


def test_a_calibration_file_read_back():
    cal = Calibration.from_dict({"schema_version": 1, "E": 0.05, "phi_deg": 100.0,
                                 "arm_length_m": 0.4, "warnings": ["narrow range of motion"]})
    _well_formed(cal, ("warnings",))
    assert [m.code for m in cal.warnings] == ["calibrate.file_warning", "calibrate.no_covariance"]
    assert cal.warnings[0] == "narrow range of motion"
    assert cal.to_dict()["warnings"][0] == "narrow range of motion"


# -- photos --------------------------------------------------------------------------------

def _photo(E, phi_deg, alpha_deg, *, name="p", condition="effort", arm_px=300.0,
           precision=1.0, **kw):
    """Points drawn by hand: a right-side photo, not rolled (image y down)."""
    axis = np.array([400.0, 300.0])
    a, f = math.radians(alpha_deg), math.radians(phi_deg)
    pad = axis + arm_px * np.array([math.cos(a), -math.sin(a)])
    joint = axis + arm_px * E * np.array([math.cos(f), -math.sin(f)])
    return PT.PhotoPoints(name=name, axis=tuple(axis), pad=tuple(pad), joint=tuple(joint),
                          precision=precision, alpha_deg=alpha_deg, condition=condition, **kw)


def _codes(res):
    return {m.code for _, m in _messages(res)}


def _photo_well_formed(res):
    _well_formed(res, ("warnings", "problems"))
    for g in res.groups.values():
        for p in g.photos:
            _well_formed(p, ("warnings", "problems"))


def test_photo_messages():
    rest_only = PT.calibrate_points([_photo(0.05, 110, -45, condition="rest")], 0.4)
    _photo_well_formed(rest_only)
    assert _one(rest_only, "photo.rest_only").startswith("photos at rest only: they show")
    moving = PT.calibrate_points([_photo(0.05 + 0.02 * k, 110, -90 + 40 * k, name=f"m{k}")
                                  for k in range(3)], 0.4)
    _photo_well_formed(moving)
    m = _one(moving, "photo.photos_disagree")
    assert 100 * m.value == pytest.approx(_number(r"up to ([\d.]+) cm", m), abs=0.05)
    aligned = PT.calibrate_points([_photo(0.0, 0.0, -45)], 0.4)
    m = _one(aligned, "photo.offset_indistinguishable_from_zero")
    assert m.value == pytest.approx(_number(r"E < ([\d.]+)", m), abs=5e-5)
    coarse = PT.calibrate_points([_photo(0.05, 100, -45, precision=3.0)], 0.4)
    _photo_well_formed(coarse)
    assert {"photo.e_imprecise", "photo.phi_imprecise"} <= _codes(coarse)
    m = _one(coarse, "photo.phi_imprecise")
    assert round(math.degrees(m.value)) == _number(r"±(\d+)°", m)
    large = PT.calibrate_points([_photo(0.3, 100, -45)], 0.4)
    assert _one(large, "photo.implausible_e").value == pytest.approx(0.3)


def test_photo_checks_name_the_photo():
    both = PT.calibrate_points([_photo(0.03, 150, -80, name="r", condition="rest"),
                                _photo(0.08, 110, -30, name="e")], 0.4)
    _photo_well_formed(both)
    m = _one(both, "photo.joint_moves_under_load")
    assert 100 * m.value == pytest.approx(_number(r"moves ([\d.]+) cm", m), abs=0.05)
    wrong_side = PT.calibrate_points([_photo(0.08, 100, -30, name="knee.png",
                                             export_side="left")], 0.4)
    _photo_well_formed(wrong_side)
    m = _one(wrong_side, "photo.side_mismatch")
    assert m.startswith("knee.png: the export states the left side") and m.value == "left"
    assert wrong_side.chosen.photos[0].problems == [m]
    assert wrong_side.chosen.photos[0].problems[0].code == "photo.side_mismatch"
    mirrored = _photo(0.08, 100, -30, name="m.png")
    mirrored.alpha_deg = 180.0 - (-30.0) - 360.0  # the arm seen from the other side
    res = PT.calibrate_points([mirrored], 0.4)
    _photo_well_formed(res)
    assert _one(res, "photo.mirrored").startswith("m.png: the arm points as if")
    level = _photo(0.08, 100, -30, name="l.png", level=((100.0, 500.0), (700.0, 500.0)))
    level.alpha_deg = -40.0
    m = _one(PT.calibrate_points([level], 0.4), "photo.alpha_against_level")
    assert math.degrees(m.value) == pytest.approx(_number(r"at (-?[\d.]+)° against", m), abs=0.05)
    mm = PT.PhotoPoints("mocap", axis=(0, 0), pad=(300, 0), joint=(-20, -30), precision=1.0,
                        unit="mm", alpha_deg=0.0)
    m = _one(PT.calibrate_points([mm], 0.4), "photo.arm_length_mismatch")
    assert m.value == pytest.approx(0.3) and m.startswith("mocap: the pad is 30.0 cm")


def test_the_sample_photos():
    specs, top = read_points_file(SAMPLES / "photo" / "knee_points.toml")
    res = PT.calibrate_points([photo_points(s) for s in specs], top["arm_length_cm"] / 100)
    _photo_well_formed(res)
    assert "photo.joint_moves_under_load" in _codes(res)
    assert pickle.loads(pickle.dumps(res)).warnings[0].code == res.warnings[0].code
