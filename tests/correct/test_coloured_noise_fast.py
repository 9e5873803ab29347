"""Apply's 95 % bounds under coloured sensor noise in fast movements (180 and 300 °/s).

Noise low-passed at 5 Hz (2nd-order Butterworth, 100 Hz sampling) is slower than a fast
movement's smooth can see: the smooth alone reads it low. The noise model then reads it
where the session holds no muscle signal: the stretches at rest (3 s before the first
movement and after the set, as real sessions have), with a longer window. Over simulated
sessions (four repetitions, an exact offset so only the noise is uncertain, the noise
estimated from each session) the bounds of the corrected peaks and samples must hold the
truth 90–97 % of the time with no warning (93–97 % under white noise). A session without a
stretch at rest cannot separate such a noise from its movements: its noise is a lower bound,
and said to be. The differences between repetitions are never taken for noise.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

TRUTH = dict(E=0.05, phi_deg=95.0, arm_length_m=0.42)
#: Four concentric repetitions of a physiological torque curve per session.
FAST = dict(protocol="isokinetic", profile="physiological", contraction="concentric", reps=4)


#: The rests of a session: before the first movement and after the set, s.
RESTS = dict(lead_s=3.0, rest_s=3.0)


def _session(rng, seed, speed, lowpass_hz, rests=RESTS):
    """(peaks inside, samples inside, noise read / true, warnings) of one session."""
    noise, level = (float(x) for x in rng.uniform([0.5, 40.0], [2.0, 200.0]))
    model = Model("offset", **TRUTH)
    df = simulate_session(model, SimulationSpec(**FAST, speeds_dps=[speed], torques_nm=[level],
                                                noise_nm=noise, lowpass_hz=lowpass_hz,
                                                seed=seed, **rests))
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


def _study(lowpass_hz, speeds, n_per_speed, seed, rests=RESTS):
    rng = np.random.default_rng(seed)
    peaks, samples, ratio, warned = [], [], [], 0
    for speed in speeds:
        for i in range(n_per_speed):
            p, s, r, w = _session(rng, seed * 100 + i + int(speed), float(speed), lowpass_hz,
                                  rests)
            peaks.extend(p)
            samples.append(s)
            ratio.append(r)
            warned += any(getattr(x, "code", "") == "correct.noise_lower_bound" for x in w)
    return np.mean(peaks), np.concatenate(samples).mean(), np.median(ratio), warned


@pytest.mark.slow
@pytest.mark.parametrize("lowpass_hz, n, least", [(5.0, 15, 0.90), (None, 10, 0.93)],
                         ids=["lowpass-5Hz", "white"])
def test_bounds_hold_the_truth_in_fast_movements(lowpass_hz, n, least):
    peak_cov, sample_cov, ratio, warned = _study(lowpass_hz, (180, 300), n,
                                                 seed=31 if lowpass_hz else 32)
    assert least <= peak_cov <= 0.97, peak_cov
    assert least <= sample_cov <= 0.97, sample_cov
    assert 0.85 <= ratio <= 1.15, ratio
    assert warned == 0


def test_without_rests_coloured_noise_is_a_lower_bound_and_said_to_be():
    """No stretch at rest (the set ends the session): 5-Hz noise in 300 °/s movements is
    read low, never widened by the differences between the repetitions, and each session
    warns that its noise is a lower bound."""
    _, _, ratio, warned = _study(5.0, (300,), 6, seed=33, rests=dict(lead_s=0.0, rest_s=0.0))
    assert warned == 6
    assert ratio < 0.9, ratio  # what the smooth sees of it: less than the truth
