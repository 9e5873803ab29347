"""Per-movement outcomes at every speed: peak torque, its bounds, the noise estimate and
the work bounds, on simulated isokinetic sessions with known truth.

The simulator's torque–angle bell has a corner at its top, the hardest case for a
smoothed peak: any window that spans a wide arc flattens it. The truth of each
movement is taken from the simulated muscle torque itself (its largest sample, its
trapezoidal integral over the limb angle), never from the correction's own output.
"""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

OFFSET = dict(E=0.08, phi_deg=110.0, arm_length_m=0.4)


def _session(speed_dps, noise_nm, seed, *, fs_hz=100.0, lowpass_hz=None, reps=3):
    spec = SimulationSpec(protocol="isokinetic", speeds_dps=[float(speed_dps)],
                          torques_nm=[150.0], profile="physiological", contraction="concentric",
                          reps=reps, noise_nm=noise_nm, lowpass_hz=lowpass_hz, fs_hz=fs_hz,
                          seed=seed)
    return simulate_session(Model("offset", **OFFSET), spec)


def _movements(df, noise_given, seed=0):
    """(result, rows): each movement's outcomes next to its truth."""
    res = correct_session(session_from_frame(df), Model("offset", **OFFSET),
                          Uncertainty(noise_nm=noise_given))
    truth = df["reference_torque_nm"].to_numpy()
    beta = np.deg2rad(df["limb_angle_deg"].to_numpy())
    raw = df["torque_nm"].to_numpy()
    mov = res.columns["movement"]
    active = np.isin(res.columns["phase"], ("con", "ecc"))
    rows = []
    for _, r in res.reps.iterrows():
        sel = mov == r["movement"]
        sign = 1.0 if r["torque_direction"] == "ccw" else -1.0
        k = int(np.argmax(sign * truth[sel]))
        idx = np.flatnonzero(sel & active)
        step = np.diff(idx) == 1  # the work integrates consecutive active samples
        work = float(np.sum(np.where(step, 0.5 * (truth[idx][1:] + truth[idx][:-1])
                                     * np.diff(beta[idx]), 0.0)))
        rows.append(dict(row=r, peak=float(sign * truth[sel][k]),
                         angle_deg=float(np.rad2deg(beta[sel][k])), work=work,
                         raw_max=float(np.max(sign * raw[sel]))))
    return res, rows


@pytest.mark.parametrize("fs_hz", [100.0, 1000.0])
@pytest.mark.parametrize("speed_dps", [60, 180, 300, 500])
def test_noise_free_peak_within_a_tenth_of_a_percent(speed_dps, fs_hz):
    # a window fixed at 0.1 s spans 30° at 300 °/s and flattened the peak by 1.5 N·m
    _, rows = _movements(_session(speed_dps, 0.0, 0, fs_hz=fs_hz), noise_given=0.0)
    assert len(rows) == 6
    for m in rows:
        err = m["row"]["peak_torque_nm"] - m["peak"]
        assert abs(err) <= 1e-3 * m["peak"], f"peak {m['row']['peak_torque_nm']:.3f} vs {m['peak']:.3f}"


def test_raw_max_is_the_largest_raw_sample():
    df = _session(300, 0.5, 3)
    _, rows = _movements(df, noise_given=0.5)
    for m in rows:
        assert m["row"]["peak_torque_raw_max_nm"] == pytest.approx(m["raw_max"], abs=1e-9)
        # the smoothed raw peak never exceeds the largest sample
        assert m["row"]["peak_torque_raw_nm"] <= m["raw_max"] + 1e-9


def _coverage(speed_dps, n_seeds, noise_nm=0.5, noise_given=0.5, **kw):
    inside, err = [], []
    for seed in range(n_seeds):
        _, rows = _movements(_session(speed_dps, noise_nm, 100 + seed, **kw), noise_given)
        for m in rows:
            r = m["row"]
            inside.append(r["peak_torque_lo_nm"] <= m["peak"] <= r["peak_torque_hi_nm"])
            err.append(r["peak_torque_nm"] - m["peak"])
    return float(np.mean(inside)), float(np.mean(err)), len(inside)


@pytest.mark.parametrize("speed_dps", [180, 300])
def test_peak_bounds_cover_the_truth(speed_dps):
    cov, bias, n = _coverage(speed_dps, 40)
    assert n == 240
    assert 0.90 <= cov <= 0.99, f"peak coverage {cov:.3f} at {speed_dps} °/s"
    assert abs(bias) < 0.15, f"mean peak error {bias:.3f} N·m"


def _estimated_noise(df):
    res = correct_session(session_from_frame(df), Model("offset", **OFFSET), Uncertainty())
    return res.summary["uncertainty"]["noise_nm"]


@pytest.mark.parametrize("fs_hz", [100.0, 1000.0])
@pytest.mark.parametrize("speed_dps", [60, 180, 300])
def test_noise_estimate_within_15_percent_of_white_noise(speed_dps, fs_hz):
    # a 0.25 s window over a 300 °/s movement took the torque curve for noise: 1.3 N·m
    # the window's arc limit trades a little torque curve taken for noise (high: wider,
    # conservative bounds) against a low-passed noise taken for signal (low: too narrow)
    for seed in range(3):
        est = _estimated_noise(_session(speed_dps, 0.5, 200 + seed, fs_hz=fs_hz))
        assert 0.85 * 0.5 <= est <= 1.2 * 0.5, f"{est:.3f} N·m at {speed_dps} °/s, seed {seed}"


@pytest.mark.parametrize("speed_dps", [60, 180, 300])
def test_noise_estimate_near_zero_without_noise(speed_dps):
    assert _estimated_noise(_session(speed_dps, 0.0, 0)) < 0.1


@pytest.mark.parametrize("fs_hz, lowpass_hz", [(100.0, None), (256.0, 11.0)],
                         ids=["white-100Hz", "11Hz-256Hz"])
def test_work_bounds_cover_the_truth(fs_hz, lowpass_hz):
    # a fixed 5-sample correlation made them 2.4× too wide for white noise and covered
    # 83 % for noise filtered at 11 Hz
    inside = []
    for seed in range(40):
        df = _session(60, 1.0, 300 + seed, fs_hz=fs_hz, lowpass_hz=lowpass_hz)
        _, rows = _movements(df, noise_given=1.0)
        inside += [m["row"]["work_lo_j"] <= m["work"] <= m["row"]["work_hi_j"] for m in rows]
    assert len(inside) == 240
    cov = float(np.mean(inside))
    assert 0.90 <= cov <= 0.99, f"work coverage {cov:.3f}"


def _block_tau(x, block):
    """Integrated correlation length from the variance of block means (independent of the
    autocorrelation sum): Var(mean of L) · L / Var(x) → τ for L ≫ τ."""
    m = x[: x.size // block * block].reshape(-1, block).mean(axis=1)
    return float(m.var() * block / x.var())


@pytest.mark.parametrize("fs_hz, lowpass_hz", [(100.0, None), (100.0, 20.0), (256.0, 11.0)])
def test_noise_correlation_length_of_pure_noise(fs_hz, lowpass_hz):
    from scipy.signal import butter, lfilter

    from isocorrect.signal.noise import noise_correlation_samples

    rng = np.random.default_rng(7)
    x = rng.standard_normal(400_000)
    truth = 1.0
    if lowpass_hz:
        b, a = butter(2, lowpass_hz / (fs_hz / 2))
        x = lfilter(b, a, x)
        # the exact τ of filtered white noise: (Σ h)² / Σ h², h the filter's impulse response
        h = lfilter(b, a, np.eye(1, 20_000)[0])
        truth = float(h.sum() ** 2 / np.sum(h ** 2))
    assert abs(_block_tau(x, 4000) / truth - 1.0) < 0.5  # the block-mean estimate agrees
    est = noise_correlation_samples(x[:5000] / x.std(), fs_hz, speed_dps=np.zeros(5000))
    assert 0.7 * truth <= est <= 1.3 * truth, f"τ {est:.2f} vs {truth:.2f} samples"


@pytest.mark.slow
@pytest.mark.parametrize("fs_hz", [100.0, 1000.0])
@pytest.mark.parametrize("speed_dps", [60, 180])
def test_angle_of_peak_sd_includes_the_noise(speed_dps, fs_hz):
    # with exact parameters only the noise moves the angle of peak: its SD was reported as 0
    err, sd = [], []
    for seed in range(20):
        _, rows = _movements(_session(speed_dps, 0.5, 400 + seed, fs_hz=fs_hz), 0.5)
        for m in rows:
            err.append(m["row"]["angle_of_peak_limb_deg"] - m["angle_deg"])
            sd.append(m["row"]["angle_of_peak_sd_deg"])
    observed, reported = float(np.std(err)), float(np.mean(sd))
    assert observed > 0.1
    assert 0.6 * observed <= reported <= 2.0 * observed, f"SD {reported:.3f}° vs {observed:.3f}°"


def test_fast_movements_do_not_shorten_the_noise_window_of_slow_ones():
    # a session mixing 60 and 300 °/s (like a Cybex export's fast returns): the 60 °/s
    # movements keep their long window, so a low-passed noise is not missed there; one
    # window sized for the top speed read 0.23 N·m here
    from isocorrect.signal.noise import estimate_noise_sd

    for seed in range(3):
        spec = SimulationSpec(protocol="isokinetic", speeds_dps=[60.0, 300.0], torques_nm=[100.0],
                              profile="physiological", contraction="concentric", reps=3,
                              noise_nm=0.5, lowpass_hz=20.0, seed=seed)
        s = session_from_frame(simulate_session(Model("offset", E=0.08, phi_deg=100), spec))
        est = estimate_noise_sd(s.torque_nm, s.sampling_rate_hz,
                                speed_dps=np.degrees(np.abs(s.alpha_dot_rad_s)))
        assert 0.35 <= est <= 0.55, f"{est:.3f} N·m, seed {seed}"


def test_fast_helpers_match_their_plain_definitions():
    # the noise residual's FFT convolution and running maximum, against numpy's own
    from isocorrect.signal.smooth import fft_convolve_valid as _fft_convolve_valid
    from isocorrect.signal.smooth import running_max as _running_max

    rng = np.random.default_rng(3)
    x = rng.standard_normal(5000)
    k = rng.standard_normal(251)
    assert np.allclose(_fft_convolve_valid(x, k), np.convolve(x, k, mode="valid"), atol=1e-9)
    for size in (1, 5, 51, 6001):
        plain = np.array([x[max(0, i - size // 2): i + size // 2 + 1].max()
                          for i in range(x.size)])
        assert np.array_equal(_running_max(x, size), plain), size


def test_a_nan_spoils_only_its_neighbourhood_at_fast_sampling():
    # long windows go through the FFT, which would spread one NaN over every sample
    from isocorrect.signal.noise import estimate_noise_sd

    rng = np.random.default_rng(4)
    tq = 50 + 0.5 * rng.standard_normal(20_000)
    tq[7000] = np.nan
    est = estimate_noise_sd(tq, 1000.0, speed_dps=np.full(tq.size, 60.0))
    assert 0.45 <= est <= 0.55
