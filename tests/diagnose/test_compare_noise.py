"""Noise-floor estimate: recovers the simulated sensor noise SD (white and low-pass)."""

import numpy as np
import pytest

from isocorrect import simulate
from isocorrect.diagnose.noise import estimate_noise_floor, noise_floor_nm, session_noise_floor
from isocorrect.io.session import session_from_frame


@pytest.mark.parametrize("protocol", ["isokinetic", "isometric"])
@pytest.mark.parametrize("lowpass", [None, 8.0])
def test_repeat_method_recovers_noise_sd(protocol, lowpass):
    # a large systematic error (offset + friction, not removed) must cancel
    df = simulate("offset+friction", params=dict(E=0.12, friction_coef=0.5), protocol=protocol,
                  speeds_dps=[60, 180], torques_nm=[20, 60], reps=4, noise_nm=0.4,
                  lowpass_hz=lowpass, seed=11)
    s = session_from_frame(df)
    nf = session_noise_floor(s)  # on the raw reading: systematic part is repeatable
    assert nf.method == "repeat"
    assert nf.sd_nm == pytest.approx(0.4, rel=0.06)
    if lowpass is None:
        assert nf.tau < 1.3
    else:
        assert nf.tau > 2.0  # filtered noise is correlated over several samples


def test_residual_noise_matches_truth_on_residual():
    df = simulate("offset", params=dict(E=0.1), speeds_dps=[90], torques_nm=[40], reps=5,
                  noise_nm=0.25, seed=2)
    resid = df["torque_nm"].to_numpy() - df["reference_torque_nm"].to_numpy()
    sd = noise_floor_nm(resid, np.deg2rad(df["angle_deg"].to_numpy()),
                        alpha_dot_rad_s=np.deg2rad(df["velocity_deg_s"].to_numpy()),
                        time_s=df["time_s"].to_numpy(), condition=df["set"], rep=df["rep"])
    assert sd == pytest.approx(0.25, rel=0.06)


def test_without_rep_labels_runs_count_as_repetitions():
    df = simulate("offset", params=dict(E=0.1), speeds_dps=[90], torques_nm=[40], reps=5,
                  noise_nm=0.25, seed=4)
    a = np.deg2rad(df["angle_deg"].to_numpy())
    nf = estimate_noise_floor(df["torque_nm"].to_numpy(), a,
                              alpha_dot_rad_s=np.deg2rad(df["velocity_deg_s"].to_numpy()),
                              time_s=df["time_s"].to_numpy())
    assert nf.method == "repeat"
    assert nf.sd_nm == pytest.approx(0.25, rel=0.08)


def test_diff_fallback_white_and_lower_bound_for_filtered():
    rng = np.random.default_rng(0)
    a = np.linspace(-np.pi / 2, 0, 5000)
    smooth = 30 * np.cos(a)  # a smooth systematic part, removed by second differences
    white = smooth + rng.normal(0, 0.3, a.size)
    nf = estimate_noise_floor(white, a, method="diff")
    assert nf.sd_nm == pytest.approx(0.3, rel=0.05)
    assert nf.lower_bound
    from scipy.signal import butter, lfilter
    b, c = butter(2, 0.1)
    col = lfilter(b, c, rng.normal(0, 1, a.size + 500))[500:]
    col = col / col.std() * 0.3
    assert estimate_noise_floor(smooth + col, a, method="diff").sd_nm < 0.15


def test_repeat_required_but_absent():
    from isocorrect.errors import InputError
    a = np.linspace(0, 1, 100)
    with pytest.raises(InputError):
        estimate_noise_floor(np.zeros(100), a, rep=np.ones(100), method="repeat")


def test_noise_free_run_gets_the_numerical_floor_and_a_diagnosis():
    from isocorrect import Model
    from isocorrect.diagnose.diagnose import diagnose_run
    from isocorrect.diagnose.noise import MIN_FLOOR_NM
    from isocorrect.diagnose.run import run_from_session

    df = simulate("offset", params=dict(E=0.1, phi_deg=80), speeds_dps=[60], torques_nm=[40],
                  reps=2, noise_nm=0.0, seed=4)
    s = session_from_frame(df)
    nf = session_noise_floor(s)
    assert nf.sd_nm == MIN_FLOOR_NM and "numerical floor" in nf.note
    d = diagnose_run(run_from_session(s), Model("offset"))
    assert d.base.reaches_floor and d.explained and d.noise_floor_nm == MIN_FLOOR_NM


@pytest.mark.parametrize("lowpass_frac", [None, 0.05], ids=["white", "lowpass-5Hz"])
def test_without_repetitions_the_floor_is_the_noise_model(lowpass_frac):
    # no repetitions, times known: the smooth residual with the low-passed noise's share put
    # back (second differences read a noise low-passed at 5 Hz of 100 Hz at a fraction)
    from scipy.signal import butter, lfilter
    rng = np.random.default_rng(3)
    t = np.arange(3000) / 100.0
    a = np.deg2rad(-90 + 90 * t / t[-1])
    e = rng.normal(0, 1, a.size + 500)
    if lowpass_frac:
        b, c = butter(2, 2 * lowpass_frac)
        e = lfilter(b, c, e)
    e = e[500:] / e[500:].std() * 0.3
    nf = estimate_noise_floor(30 * np.cos(a) + e, a, time_s=t)
    assert nf.method == "smooth"
    # a low-passed noise: its corner fitted from one run of 3000 samples, ±20 %
    assert nf.sd_nm == pytest.approx(0.3, rel=0.2 if lowpass_frac else 0.1)
    assert (nf.tau > 5) == bool(lowpass_frac)
