"""Are the 95 % bounds honest? Coverage on simulated sessions with known truth.

Each session has its own true offset, direction, limb mass and centre of
mass; the correction is given values drawn from their stated uncertainty
around the truth (the calibration itself is uncertain), and either the true
sensor-noise SD or none (then it is estimated from each session; the noise is
low-passed at 20 Hz as in real exports). The bounds must contain the true muscle torque 93–97 % of the time,
pooled over samples, and contain the true peak torque of each movement
93–97 % of the time.
"""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

N_SESSIONS = 300


def _one(rng, i, noise_given=True):
    truth = dict(E=rng.uniform(0.02, 0.12), phi_deg=rng.uniform(60, 130), arm_length_m=0.4,
                 limb_mass_kg=rng.uniform(3.0, 6.0), limb_com_m=rng.uniform(0.15, 0.25))
    sd_E, sd_phi = 0.01, 6.0
    rho = 0.4
    cov = np.array([[sd_E ** 2, rho * sd_E * sd_phi], [rho * sd_E * sd_phi, sd_phi ** 2]])
    sd_m, sd_l = 0.1 * truth["limb_mass_kg"], 0.015
    noise = rng.uniform(0.3, 1.5)
    spec = SimulationSpec(protocol="isokinetic", speeds_dps=[float(rng.choice([60, 120, 180]))],
                          torques_nm=[float(rng.uniform(40, 200))], profile="physiological",
                          contraction="concentric", reps=2, noise_nm=noise, lowpass_hz=20.0,
                          seed=1000 + i)
    df = simulate_session(Model("offset+gravity", **truth), spec)
    e_phi = rng.multivariate_normal([truth["E"], truth["phi_deg"]], cov)
    stated = dict(truth, E=float(np.clip(e_phi[0], 0.0, 0.5)), phi_deg=float(e_phi[1]),
                  limb_mass_kg=float(truth["limb_mass_kg"] + sd_m * rng.standard_normal()),
                  limb_com_m=float(truth["limb_com_m"] + sd_l * rng.standard_normal()))
    unc = Uncertainty.build({"limb_mass_kg": sd_m, "limb_com_m": sd_l},
                            [(("E", "phi_deg"), cov)],
                            noise_nm=noise if noise_given else None)
    res = correct_session(session_from_frame(df), Model("offset+gravity", **stated), unc)
    truth_c = df["reference_torque_nm"].to_numpy()
    cols = res.columns
    inside = (cols["torque_lo_nm"] <= truth_c) & (truth_c <= cols["torque_hi_nm"])
    reps = res.reps
    peak_in = []
    mov = cols["movement"]
    for _, row in reps.iterrows():
        sel = mov == row["movement"]
        sign = 1.0 if row["torque_direction"] == "ccw" else -1.0
        true_peak = float(np.max(sign * truth_c[sel]))
        peak_in.append(row["peak_torque_lo_nm"] <= true_peak <= row["peak_torque_hi_nm"])
    return inside, np.array(peak_in)


@pytest.mark.slow
@pytest.mark.parametrize("noise_given", [True, False], ids=["noise-given", "noise-estimated"])
def test_bounds_cover_true_torque_95_percent(noise_given):
    rng = np.random.default_rng(20240601)
    samples, peaks = [], []
    for i in range(N_SESSIONS):
        s, p = _one(rng, i, noise_given)
        samples.append(s)
        peaks.append(p)
    sample_cov = float(np.mean(np.concatenate(samples)))
    peak_cov = float(np.mean(np.concatenate(peaks)))
    n_peaks = int(np.concatenate(peaks).size)
    assert n_peaks >= 4 * N_SESSIONS
    assert 0.93 <= sample_cov <= 0.97, f"per-sample coverage {sample_cov:.3f}"
    assert 0.93 <= peak_cov <= 0.97, f"per-movement peak coverage {peak_cov:.3f} (n={n_peaks})"


@pytest.mark.slow
def test_isometric_peak_bounds_are_at_least_nominal():
    # a plateau lets noise inflate the maximum most; the bound is conservative there
    rng = np.random.default_rng(5)
    inside = []
    for i in range(150):
        truth = dict(E=rng.uniform(0.02, 0.12), phi_deg=rng.uniform(60, 130), arm_length_m=0.4,
                     limb_mass_kg=rng.uniform(3, 6), limb_com_m=rng.uniform(0.15, 0.25))
        noise = rng.uniform(0.3, 1.5)
        cov = np.diag([0.01 ** 2, 36.0])
        spec = SimulationSpec(protocol="isometric", range_deg=(-80, -10), n_angles=4,
                              torques_nm=[float(rng.uniform(40, 200))], reps=1, noise_nm=noise,
                              lowpass_hz=20.0, seed=i)
        df = simulate_session(Model("offset+gravity", **truth), spec)
        e = rng.multivariate_normal([truth["E"], truth["phi_deg"]], cov)
        sd_m = 0.1 * truth["limb_mass_kg"]
        stated = dict(truth, E=float(max(e[0], 0.0)), phi_deg=float(e[1]),
                      limb_mass_kg=truth["limb_mass_kg"] + sd_m * rng.standard_normal(),
                      limb_com_m=truth["limb_com_m"] + 0.015 * rng.standard_normal())
        unc = Uncertainty.build({"limb_mass_kg": sd_m, "limb_com_m": 0.015},
                                [(("E", "phi_deg"), cov)], noise_nm=noise)
        res = correct_session(session_from_frame(df), Model("offset+gravity", **stated), unc)
        truth_c = df["reference_torque_nm"].to_numpy()
        for _, r in res.reps.iterrows():
            tp = float(np.max(truth_c[res.columns["movement"] == r["movement"]]))
            inside.append(r["peak_torque_lo_nm"] <= tp <= r["peak_torque_hi_nm"])
    cov_ = float(np.mean(inside))
    assert len(inside) == 600
    assert 0.93 <= cov_ <= 0.995, f"isometric peak coverage {cov_:.3f}"
