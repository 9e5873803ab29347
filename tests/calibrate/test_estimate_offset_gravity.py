"""estimate-offset with the limb's weight: the ergometer's gravity residual (a weighing done
with the offset present, docs/physics.md §2) biases a reference fit that leaves it out; with the limb
given it follows E and φ and the intervals cover the truth.

Truth comes from simulated sessions (isocorrect.physics.simulation with the offset+gravity model),
never from the fitting code.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from isocorrect.calibrate.estimate import estimate_offset
from isocorrect.calibrate.problems import reading_with_gravity
from isocorrect.calibrate.schema import load_calibration
from isocorrect.cli.main import main
from isocorrect.io.session import session_from_frame
from isocorrect.io.write import write_table
from isocorrect.physics.kinematics import Kinematics
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

TRUE = dict(E=0.075, phi_deg=100.0, arm_length_m=0.4)
LIMB = dict(limb_mass_kg=4.5, limb_com_m=0.2)
MGL = 4.5 * 9.80665 * 0.2


def _model(gravity_model="perfect", **kw):
    return Model("offset+gravity", **TRUE, **LIMB, gravity_model=gravity_model, **kw)


def _holds(seed, model=None, **kw):
    """Isometric holds like the clinic sample: 5 angles over −80…−10°, 0.5 N·m noise at 20 Hz."""
    spec = dict(protocol="isometric", range_deg=(-80.0, -10.0), n_angles=5, torques_nm=[100.0],
                reps=1, fs_hz=100.0, noise_nm=0.5, lowpass_hz=20.0, hold_s=1.0, rise_s=0.3,
                rest_s=0.2, seed=seed)
    spec.update(kw)
    return simulate_session(model or _model(), SimulationSpec(**spec))


def _covers(interval, truth):
    return interval[0] <= truth <= interval[1]


def _cli(args, capsys):
    with pytest.raises(SystemExit) as ei:
        main(args)
    out = capsys.readouterr()
    return ei.value.code, out.out, out.err


# -- the fitted reading is the forward model -----------------------------------------------

@pytest.mark.parametrize("gm,wa", [("none", 0.0), ("perfect", 0.0), ("weigh", -30.0)])
def test_reading_with_gravity_is_the_forward_model(gm, wa):
    a = np.deg2rad(np.linspace(-110, 30, 57))
    c = np.linspace(10, 160, 57)
    m = Model("offset+gravity", E=0.09, phi_deg=115, arm_length_m=0.4, **LIMB,
              gravity_model=gm, weigh_angle_deg=wa)
    want = m.forward(Kinematics.static(a), c)
    got = reading_with_gravity(a, c, 0.09, math.radians(115), MGL, gm, math.radians(wa))
    assert np.allclose(got, want, atol=1e-9)


def test_perfect_weighing_residual_is_the_papers_delta_g():
    # R = V·(C − ΔG), ΔG = m g l_G (cos β − cos α / V): an independent form of the same term
    from isocorrect.physics.geometry import Geometry

    a = np.deg2rad(np.linspace(-100, 10, 40))
    g = Geometry.at(a, 0.1, math.radians(90), 0.4)
    dG = MGL * (np.cos(g.beta_rad) - np.cos(a) / g.V)
    got = reading_with_gravity(a, 50.0, 0.1, math.radians(90), MGL, "perfect")
    assert np.allclose(got, g.V * (50.0 - dG), atol=1e-9)
    assert abs(dG).max() == pytest.approx(MGL * 0.1, rel=0.15)  # ΔG_max ≈ m g l_G E


# -- the bias, and its removal -----------------------------------------------------------------

def test_fit_without_the_limb_is_biased_and_says_so():
    s = session_from_frame(_holds(0))
    est = estimate_offset([s], method="reference", arm_length_m=0.4)
    off = abs(est.E - TRUE["E"]) > 0.002
    assert off or not _covers(est.E_interval, TRUE["E"])
    assert not _covers(est.phi_interval_deg, TRUE["phi_deg"])
    g = est.gravity
    assert g["modelled"] is False
    # the example limb's predicted shift has the sign and size of the actual bias
    assert g["example_dE"] < 0 and abs(g["example_dE"] - (est.E - TRUE["E"])) < 0.0015
    # the Python caller is told the keywords it can give (the command line says its options)
    assert any("shape of an unmodelled limb weight" in w and "`limb_mass_kg`" in w
               and "`limb_com_m`" in w and "--" not in w for w in est.warnings)


def test_fit_with_the_limb_contains_the_truth():
    s = session_from_frame(_holds(0))
    est = estimate_offset([s], method="reference", arm_length_m=0.4, **LIMB)
    assert _covers(est.E_interval, TRUE["E"])
    assert _covers(est.phi_interval_deg, TRUE["phi_deg"])
    assert est.gravity["modelled"] and est.gravity["model"] == "perfect"
    assert est.gravity["mgl_nm"] == pytest.approx(MGL)
    assert not any("unmodelled limb" in w for w in est.warnings)


@pytest.mark.slow
def test_limb_aware_fit_coverage_and_unaware_fit_bias():
    n = 200
    cov_e = cov_p = 0
    for k in range(n):
        s = session_from_frame(_holds(1000 + k))
        est = estimate_offset([s], method="reference", arm_length_m=0.4, **LIMB)
        cov_e += _covers(est.E_interval, TRUE["E"])
        cov_p += _covers(est.phi_interval_deg, TRUE["phi_deg"])
    # 95 % intervals: 190 expected; 180 is 3.2 SD below, 200/200 would mean far too wide
    assert 180 <= cov_e < n and 180 <= cov_p < n, (cov_e, cov_p)
    # the same runs without the limb: the intervals mostly miss, and the warning fires
    miss = warned = 0
    for k in range(30):
        s = session_from_frame(_holds(1000 + k))
        est = estimate_offset([s], method="reference", arm_length_m=0.4)
        miss += not _covers(est.E_interval, TRUE["E"])
        warned += est.gravity["residual_looks_like_gravity"]
    assert miss >= 20 and warned >= 27, (miss, warned)


@pytest.mark.slow
def test_no_gravity_warning_on_offset_only_runs():
    m = Model("offset", **TRUE)
    warned = 0
    for k in range(40):
        est = estimate_offset([session_from_frame(_holds(2000 + k, m))], method="reference")
        warned += est.gravity["residual_looks_like_gravity"]
        assert any("not modelled" in n for n in est.notes)
    assert warned <= 4, warned  # a one-sided 2.5 % test: ~1 expected


@pytest.mark.parametrize("gm", ["none", "weigh"])
def test_other_ergometer_gravity_models(gm):
    model = _model(gm, weigh_angle_deg=-30.0)
    s = session_from_frame(_holds(5, model))
    wa = -30.0 if gm == "weigh" else None
    est = estimate_offset([s], method="reference", gravity_model=gm, weigh_angle_deg=wa, **LIMB)
    assert _covers(est.E_interval, TRUE["E"]) and _covers(est.phi_interval_deg, TRUE["phi_deg"])
    assert est.gravity["model"] == gm
    # the wrong model (perfect) misses
    bad = estimate_offset([s], method="reference", gravity_model="perfect", **LIMB)
    assert not (_covers(bad.E_interval, TRUE["E"]) and _covers(bad.phi_interval_deg,
                                                                  TRUE["phi_deg"]))


def test_weigh_angle_alone_means_weigh():
    s = session_from_frame(_holds(6, _model("weigh", weigh_angle_deg=-30.0)))
    est = estimate_offset([s], method="reference", weigh_angle_deg=-30.0, **LIMB)
    assert est.gravity["model"] == "weigh" and est.gravity["weigh_angle_deg"] == -30.0
    assert _covers(est.E_interval, TRUE["E"])


def test_fit_limb_weight_when_the_run_pins_it():
    # three torque levels over a wide range: m·g·l_G is identifiable
    s = session_from_frame(_holds(7, range_deg=(-100.0, 10.0), n_angles=8,
                                  torques_nm=[30.0, 80.0, 150.0]))
    est = estimate_offset([s], method="reference", fit_mgl=True)
    assert est.mgl_nm is not None and _covers(est.mgl_interval_nm, MGL)
    assert _covers(est.E_interval, TRUE["E"]) and _covers(est.phi_interval_deg, TRUE["phi_deg"])
    assert est.gravity["fitted"] and est.identifiable


def test_default_fit_unchanged_without_limb():
    # no limb options: the (E, φ) fit is the offset-only fit it always was
    from isocorrect.calibrate import problems as M

    df = _holds(8, Model("offset", **TRUE))
    s = session_from_frame(df)
    est = estimate_offset([s], method="reference")
    sel = np.abs(df["reference_torque_nm"].to_numpy()) > est.min_reference_nm
    prob = M.reference_problem(np.deg2rad(df["angle_deg"].to_numpy()[sel]),
                               df["reference_torque_nm"].to_numpy()[sel],
                               df["torque_nm"].to_numpy()[sel])
    sol = M.solve(prob)
    assert est.E == pytest.approx(sol.x[0], abs=1e-9)


def test_limb_angle_method_ignores_the_limb_and_says_so():
    df = _holds(9)
    est = estimate_offset([session_from_frame(df)], method="limb-angle", **LIMB)
    assert any("limb-angle: the limb's weight does not enter" in n for n in est.notes)


# -- command line --------------------------------------------------------------------------

@pytest.fixture
def grav_run(tmp_path):
    p = tmp_path / "holds run.csv"
    write_table(_holds(0), p, {"command": "test"})
    return p


def test_cli_limb_options_write_settings(tmp_path, grav_run, capsys):
    out = tmp_path / "cal.toml"
    code, stdout, err = _cli(["estimate-offset", str(grav_run), "--arm-length-cm", "40",
                              "--limb-mass-kg", "4.5", "--limb-com-cm", "20", "-o", str(out)],
                             capsys)
    assert code == 0, err
    assert "gravity      limb 4.5 kg at 20 cm" in stdout
    cal = load_calibration(out)
    assert cal.interval["E"][0] <= 0.075 <= cal.interval["E"][1]
    assert cal.gravity["modelled"] is True and cal.gravity["model"] == "perfect"
    assert cal.gravity["limb_mass_kg"] == 4.5 and cal.gravity["limb_com_m"] == 0.2
    st = cal.provenance["settings"]
    assert st["limb_mass_kg"] == 4.5 and st["limb_com_cm"] == 20 and st["gravity"] == "perfect"


def test_cli_without_limb_says_gravity_not_modelled(grav_run, capsys):
    code, stdout, err = _cli(["estimate-offset", str(grav_run), "--arm-length-cm", "40"], capsys)
    assert code == 0, err
    assert "gravity      NOT modelled" in stdout and "4.5 kg limb at 20 cm" in stdout
    assert "--limb-mass-kg" in err


def test_cli_json_has_gravity(grav_run, capsys):
    code, stdout, _ = _cli(["estimate-offset", str(grav_run), "--arm-length-cm", "40", "--json",
                            "--limb-mass-kg", "4.5", "--limb-com-cm", "20"], capsys)
    rec = json.loads(stdout)
    assert code == 0 and rec["gravity"]["mgl_nm"] == pytest.approx(MGL)


@pytest.mark.parametrize("extra,words", [
    (["--limb-mass-kg", "4.5"], "--limb-com-cm"),
    (["--limb-com-cm", "20"], "--limb-mass-kg"),
    (["--gravity", "table"], "--gravity"),
    (["--limb-mass-kg", "-1", "--limb-com-cm", "20"], "positive"),
    (["--gravity", "weigh", "--weigh-angle-deg", "90", "--limb-mass-kg", "4", "--limb-com-cm",
      "20"], "--weigh-angle-deg"),
    (["--method", "gravity", "--gravity", "perfect"], "gravity correction off"),
])
def test_cli_bad_gravity_options_exit_2(tmp_path, grav_run, capsys, extra, words):
    out = tmp_path / "cal.toml"
    code, _, err = _cli(["estimate-offset", str(grav_run), "--arm-length-cm", "40", "-o",
                         str(out), *extra], capsys)
    assert code == 2 and words in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("args,words,option", [
    (["--arm-length-cm", "0.4"], "arm length 0.4 cm is outside the plausible 10–80 cm",
     "--arm-length-cm"),
    (["--arm-length-cm", "400"], "arm length 400 cm is outside", "--arm-length-cm"),
    (["--arm-length-cm", "40", "--limb-mass-kg", "45", "--limb-com-cm", "20"],
     "limb mass 45 kg is outside", "--limb-mass-kg"),
    (["--arm-length-cm", "40", "--limb-mass-kg", "4.5", "--limb-com-cm", "0.2"],
     "limb centre of mass 0.2 cm is outside", "--limb-com-cm"),
])
def test_cli_implausible_values_warn(grav_run, capsys, args, words, option):
    code, _, err = _cli(["estimate-offset", str(grav_run), *args], capsys)
    line = next(ln for ln in err.splitlines() if words in ln)
    assert line.startswith("warning: ") and line.endswith(f"check {option} and its unit"), err
    assert "`" not in line


def test_cli_plausible_arm_length_does_not_warn(grav_run, capsys):
    _, _, err = _cli(["estimate-offset", str(grav_run), "--arm-length-cm", "40"], capsys)
    assert "plausible" not in err


@pytest.mark.slow
def test_gravity_method_misfit_hint_names_commands_that_run(tmp_path, real_data, capsys):
    # a clinical CON-TREX export: no reference torque and no limb angle, so compare and
    # diagnose cannot run on it; the hint must name what can
    f = real_data / "contrex" / "CTM387.CTM"
    if not f.exists():
        pytest.skip("CTM387.CTM not among the real exports")
    code, _, err = _cli(["estimate-offset", str(f), "--arm-length-cm", "40"], capsys)
    hint = [ln for ln in err.splitlines() if "noise floor" in ln and "residual RMS" in ln]
    assert hint, err
    assert "isocorrect compare" not in hint[0] and "isocorrect diagnose" not in hint[0]
    assert "isocorrect inspect" in hint[0] and "--plot" in hint[0]
    # and what it names does run on that file
    code2, _, err2 = _cli(["inspect", str(f)], capsys)
    assert code2 == 0, err2
    png = tmp_path / "res.png"
    code3, _, err3 = _cli(["estimate-offset", str(f), "--arm-length-cm", "40", "--force",
                           "--plot", str(png)], capsys)
    assert code3 == 0 and png.stat().st_size > 0, err3
