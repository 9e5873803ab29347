"""apply on fast isokinetic sessions with a heavy limb: peaks and bounds at the ramps.

Virtual sessions at 300 °/s, 100 Hz, limb inertia 0.6 kg·m², the muscle torque
peaking inside the acceleration ramp that starts each movement, the acceleration
column dropped (α̈ comes from the velocity channel). Over several seeds, with the
simulator's exact velocity and with white noise added to the velocity channel: the
95 % bounds hold the true muscle torque 93–97 % of the samples, each true peak lies
within its movement's bounds at the rate the same sessions without a limb give, and
no corrected peak sits on a spike at a ramp start. The acceleration's noise is in the
bounds: their SD matches a Monte Carlo over velocity-noise realisations.
"""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame

NOISE_NM = 0.8


def _truth(inertia=0.6):
    return Model("offset+inertia", E=0.08, phi_deg=95.0, arm_length_m=0.4,
                 limb_inertia_kgm2=inertia)


def _frame(seed, inertia=0.6, noise_nm=NOISE_NM):
    df = simulate_session(_truth(inertia), SimulationSpec(
        speeds_dps=[300], torques_nm=[60], reps=3, noise_nm=noise_nm, seed=seed, ramp_s=0.1,
        profile="physiological", contraction="concentric", peak_angle_deg=-82.0,
        pause_s=0.2))
    return df.drop(columns=["acceleration_deg_s2"])


def _scores(df, inertia=0.6, noise_nm=NOISE_NM):
    res = correct_session(session_from_frame(df), _truth(inertia), Uncertainty(noise_nm=noise_nm))
    truth = df["reference_torque_nm"].to_numpy()
    cols = res.columns
    inside = (cols["torque_lo_nm"] <= truth) & (truth <= cols["torque_hi_nm"])
    peaks_in, peak_z = [], []
    for _, row in res.reps.iterrows():
        sel = cols["movement"] == row["movement"]
        sign = 1.0 if row["torque_direction"] == "ccw" else -1.0
        true_peak = float(np.max(sign * truth[sel]))
        peaks_in.append(row["peak_torque_lo_nm"] <= true_peak <= row["peak_torque_hi_nm"])
        half = 0.5 * (row["peak_torque_hi_nm"] - row["peak_torque_lo_nm"])
        peak_z.append((row["peak_torque_nm"] - true_peak) / (half / 1.96))
    return inside, np.array(peaks_in), np.array(peak_z), res


def _velocity_noise(df, sd_dps, seed):
    out = df.copy()
    rng = np.random.default_rng(seed)
    out["velocity_deg_s"] = out["velocity_deg_s"] + sd_dps * rng.standard_normal(len(out))
    return out


@pytest.mark.parametrize("velocity_noise_dps", [0.0, 0.5])
def test_bounds_hold_the_truth_at_the_ramps(velocity_noise_dps):
    inside, peaks_in, peak_z, base_in = [], [], [], []
    for seed in range(8):
        df = _frame(seed)
        i, p, z, _ = _scores(_velocity_noise(df, velocity_noise_dps, 50 + seed))
        inside.append(i)
        peaks_in.append(p)
        peak_z.append(z)
        base_in.append(_scores(_frame(seed, inertia=0.0), inertia=0.0)[1])
    inside = np.concatenate(inside)
    assert 0.93 <= inside.mean() <= 0.97
    peaks_in, base_in = np.concatenate(peaks_in), np.concatenate(base_in)
    # the smoothed-peak estimator has its own rate without any limb; inertia costs nothing
    assert peaks_in.mean() >= base_in.mean() - 1.0 / peaks_in.size
    # no peak on a spike: every corrected peak within 4 SD of the truth
    assert np.max(np.abs(np.concatenate(peak_z))) < 4.0


@pytest.mark.slow
def test_acceleration_noise_is_in_the_bounds():
    df = _frame(3, noise_nm=0.0)
    sd_v = 0.5
    runs = [_scores(_velocity_noise(df, sd_v, 200 + k), noise_nm=0.0)[3] for k in range(60)]
    c = np.array([r.columns["torque_corrected_nm"] for r in runs])
    reported = np.median([r.columns["torque_sd_nm"] for r in runs], axis=0)
    moving = reported > 0
    assert moving.mean() > 0.1  # the ramps (the cruise holds its commanded speed)
    spread = c.std(axis=0)
    ratio = spread[moving] / reported[moving]
    assert 0.75 < np.median(ratio) < 1.25
    # where the bounds claim no acceleration noise, none is there, but for a sample or two
    # at each edge of the commanded stretches (the noise decides where they start)
    unclaimed = ~moving & (spread > 0.05 * np.median(reported[moving]))
    edges = np.count_nonzero(np.diff(moving.astype(int)))
    assert np.count_nonzero(unclaimed) <= 2 * edges
