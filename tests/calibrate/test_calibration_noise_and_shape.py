"""estimate-offset under coloured sensor noise, and the residual's shape.

- No misfit warning on calibrations without a misfit whose noise is low-passed at 5 Hz (the
  smoother alone read it at 40 %: every such run was called a misfit), and the noise floor is
  the true noise; a real misfit (a strap pulling the pad) still warns.
- A torque-sensor gain error (reading × 1.03) and an angle-encoder zero error (3° on a passive
  sweep) are named by their catalogue effect, the intervals of E and φ are widened, and the
  run that measures them is said; clean runs get no such warning.
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers_calib import TRUE, iso_run, session

from isocorrect.calibrate.estimate import estimate_offset
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session


def _misfit(est) -> bool:
    return any("noise floor" in w for w in est.warnings)


def _shape(est) -> list[str]:
    return [w for w in est.warnings if "the residual has the shape of" in w]


@pytest.mark.parametrize("lowpass_hz", [None, 5.0], ids=["white", "lowpass-5Hz"])
def test_no_false_misfit_and_the_floor_is_the_noise(lowpass_hz):
    rng = np.random.default_rng(31)
    ratio = []
    for k in range(12):
        noise = float(rng.uniform(0.2, 0.6))
        df = iso_run(noise_nm=noise, lowpass_hz=lowpass_hz, seed=300 + k)
        est = estimate_offset([session(df)], method="reference")
        assert not _misfit(est), est.warnings
        assert not _shape(est), est.warnings
        ratio.append(est.noise_floor / noise)
    assert 0.8 <= float(np.median(ratio)) <= 1.2, ratio


def test_a_real_misfit_still_warns_under_coloured_noise():
    model = Model("offset+strap", **TRUE, strap_k_n_per_m=20000.0, strap_angle_deg=-45.0)
    warned = 0
    for k in range(6):
        df = iso_run(model=model, noise_nm=0.3, lowpass_hz=5.0, seed=400 + k)
        warned += _misfit(estimate_offset([session(df)], method="reference"))
    assert warned == 6


def test_a_torque_gain_error_is_named_and_widens_the_intervals():
    model = Model("offset+torque_gain", **TRUE, torque_gain_error=0.03)
    for k in range(4):
        df = iso_run(model=model, noise_nm=0.3, seed=500 + k)
        clean = estimate_offset([session(iso_run(noise_nm=0.3, seed=500 + k))], method="reference")
        est = estimate_offset([session(df)], method="reference")
        (w,) = _shape(est)
        assert "torque_gain" in w and "hang a known weight" in w
        rec = est.shape["torque_gain"]
        assert rec["found"] and 0.015 < rec["value"] < 0.045
        # the offset fit alone is pulled off the truth; the widened interval holds it
        assert not est.E - 0.005 <= TRUE["E"] <= est.E + 0.005
        assert est.E_interval[0] <= TRUE["E"] <= est.E_interval[1]
        half = est.E_interval[1] - est.E_interval[0]
        assert half > 3 * (clean.E_interval[1] - clean.E_interval[0])
        assert est.to_dict()["sensor_effects"]["torque_gain"]["found"]
        assert any("torque_gain" in w for w in est.to_calibration().warnings)


def _sweep(seed, zero_deg=0.0, noise=0.3):
    model = Model("offset+gravity+angle_zero", **TRUE, limb_mass_kg=4.5, limb_com_m=0.2,
                  gravity_model="none", angle_zero_deg=zero_deg)
    spec = SimulationSpec(protocol="passive", range_deg=(-90.0, 0.0), speeds_dps=[10.0],
                          reps=2, fs_hz=100.0, noise_nm=noise, seed=seed)
    return session(simulate_session(model, spec))


def test_an_angle_zero_error_on_a_gravity_sweep_is_named():
    for k in range(4):
        est = estimate_offset([_sweep(600 + k, zero_deg=3.0, noise=0.2)], method="gravity")
        (w,) = _shape(est)
        assert "angle_zero" in w and "spirit level" in w
        assert 1.5 < est.shape["angle_zero"]["value"] < 4.5
        assert est.phi_interval_deg[0] <= TRUE["phi_deg"] <= est.phi_interval_deg[1]


@pytest.mark.slow
def test_clean_sweeps_get_no_shape_warning():
    for k in range(6):
        est = estimate_offset([_sweep(700 + k)], method="gravity")
        assert not _shape(est), est.warnings
        assert abs(est.shape["angle_zero"]["z"]) < 3.0
