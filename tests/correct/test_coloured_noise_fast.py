"""Apply's 95 % bounds under coloured sensor noise in fast movements (180 and 300 °/s).

Noise low-passed at 5 Hz (2nd-order Butterworth, 100 Hz sampling) is slower than a fast
movement's smooth can see: the smooth alone reads it low and warned that the bounds may
be too narrow. The noise model then takes its SD from the differences between
repetitions at the same angle, pooled over the run. Over simulated sessions (four
repetitions, an exact offset so only the noise is uncertain, the noise estimated from each
session) the bounds of the corrected peaks and samples must hold the truth 93–97 % of the
time with no warning, and white noise must stay right at the same speeds.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.model import Model
from isocorrect.simulation import SimulationSpec, simulate_session

TRUTH = dict(E=0.05, phi_deg=95.0, arm_length_m=0.42)
#: Four concentric repetitions of a physiological torque curve per session.
FAST = dict(protocol="isokinetic", profile="physiological", contraction="concentric", reps=4)


def _session(rng, seed, speed, lowpass_hz):
    """(peaks inside, samples inside, noise read / true, warnings) of one session."""
    noise, level = (float(x) for x in rng.uniform([0.5, 40.0], [2.0, 200.0]))
    model = Model("offset", **TRUTH)
    df = simulate_session(model, SimulationSpec(**FAST, speeds_dps=[speed], torques_nm=[level],
                                                noise_nm=noise, lowpass_hz=lowpass_hz,
                                                seed=seed))
    res = correct_session(session_from_frame(df), model, Uncertainty())
    truth = df["reference_torque_nm"].to_numpy()
    cols = res.columns
    # each movement's true peak, in the movement's torque direction
    true_peak = pd.Series(truth).groupby(cols["movement"]).agg(["max", "min"])
    reps = res.reps.set_index("movement")
    peak = np.where(reps["torque_direction"] == "ccw", true_peak.loc[reps.index, "max"],
                    -true_peak.loc[reps.index, "min"])
    peaks = list((reps["peak_torque_lo_nm"] <= peak) & (peak <= reps["peak_torque_hi_nm"]))
    samples = (cols["torque_lo_nm"] <= truth) & (truth <= cols["torque_hi_nm"])
    return (peaks, samples, res.summary["uncertainty"]["noise_nm"] / noise,
            res.summary.get("warnings", []))


def _study(lowpass_hz, speeds, n_per_speed, seed):
    rng = np.random.default_rng(seed)
    peaks, samples, ratio, warned = [], [], [], 0
    for speed in speeds:
        for i in range(n_per_speed):
            p, s, r, w = _session(rng, seed * 100 + i + int(speed), float(speed), lowpass_hz)
            peaks.extend(p)
            samples.append(s)
            ratio.append(r)
            warned += any("too narrow" in x for x in w)
    return np.mean(peaks), np.concatenate(samples).mean(), np.median(ratio), warned


@pytest.mark.parametrize("lowpass_hz, n", [(5.0, 20), (None, 10)], ids=["lowpass-5Hz", "white"])
def test_bounds_hold_the_truth_in_fast_movements(lowpass_hz, n):
    peak_cov, sample_cov, ratio, warned = _study(lowpass_hz, (180, 300), n,
                                                 seed=31 if lowpass_hz else 32)
    assert 0.93 <= peak_cov <= 0.97, peak_cov
    assert 0.93 <= sample_cov <= 0.97, sample_cov
    assert 0.85 <= ratio <= 1.15, ratio
    assert warned == 0
