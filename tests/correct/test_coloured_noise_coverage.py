"""Apply's 95 % bounds on the corrected peak torque hold the truth 93–97 % of the time with the
sensor noise estimated from each session, under white noise and under noise low-passed at 5 Hz
(2nd-order Butterworth, 100 Hz sampling; the smoother alone read it half as large).

Each simulated session (isokinetic, 60–120 °/s, four repetitions, an exact offset so only the
noise is uncertain, 3 s at rest before the first movement and after the set, as real sessions
have) gives eight peaks; 90 sessions give 720 peaks. The band is 93–97 % under white noise,
90–97 % under the low-passed one (its SD and corner are read from fewer independent samples). The peaks of one session
share its noise estimate, so they are not independent: with about 90–720 independent draws
the binomial SD of a 95 % coverage is 0.8–2.3 points, and the 93–97 % band is ±1–2.5 SD.
"""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

N_SESSIONS = 90
TRUTH = dict(E=0.06, phi_deg=100.0, arm_length_m=0.4)


def _peaks_inside(rng, seed, lowpass_hz):
    """Whether each movement's true peak lies within the bounds, and the noise read / true."""
    noise = float(rng.uniform(0.5, 2.0))
    spec = SimulationSpec(protocol="isokinetic", speeds_dps=[float(rng.choice([60, 90, 120]))],
                          torques_nm=[float(rng.uniform(40, 200))], profile="physiological",
                          contraction="concentric", reps=4, noise_nm=noise,
                          lowpass_hz=lowpass_hz, seed=seed, lead_s=3.0, rest_s=3.0)
    df = simulate_session(Model("offset", **TRUTH), spec)
    res = correct_session(session_from_frame(df), Model("offset", **TRUTH), Uncertainty())
    truth = df["reference_torque_nm"].to_numpy()
    mov = res.columns["movement"]
    inside = []
    for _, row in res.reps.iterrows():
        sign = 1.0 if row["torque_direction"] == "ccw" else -1.0
        peak = float(np.max(sign * truth[mov == row["movement"]]))
        inside.append(row["peak_torque_lo_nm"] <= peak <= row["peak_torque_hi_nm"])
    return inside, res.summary["uncertainty"]["noise_nm"] / noise


@pytest.mark.slow
@pytest.mark.parametrize("lowpass_hz", [None, 5.0], ids=["white", "lowpass-5Hz"])
def test_peak_bounds_hold_the_truth_95_percent(lowpass_hz):
    rng = np.random.default_rng(880 if lowpass_hz else 881)
    inside, ratio = [], []
    for i in range(N_SESSIONS):
        ins, r = _peaks_inside(rng, 7000 + i, lowpass_hz)
        inside.extend(ins)
        ratio.append(r)
    assert len(inside) == 8 * N_SESSIONS
    cov = float(np.mean(inside))
    least = 0.90 if lowpass_hz else 0.93
    assert least <= cov <= 0.97, f"peak coverage {cov:.3f} (n={len(inside)})"
    # the noise is read right on average, not half of it
    assert 0.85 <= float(np.median(ratio)) <= 1.15, f"noise read / true {np.median(ratio):.2f}"
