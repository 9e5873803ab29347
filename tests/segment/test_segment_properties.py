"""The segmentation finds as many isometric contractions and repetitions as were made, and
never raises, over drift speeds, noise levels, hold lengths, sampling rates and counts."""

from __future__ import annotations

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

from isocorrect.physics.model import Model  # noqa: E402
from isocorrect.segment import contraction_timing, segment  # noqa: E402
from isocorrect.segment.result import STILL_DPS, SWEEP_MIN_TOP_DPS  # noqa: E402
from isocorrect.physics.simulation import SimulationSpec, simulate_session  # noqa: E402
from isocorrect.units import DEG  # noqa: E402


def contractions(k, hold_s, rest_s, rise_s, fs, amp, noise_frac, drift_dps, zero_drift_frac,
                 seed):
    """Hand-built isometric series: ``k`` raised-cosine contractions on a drifting zero, the
    arm creeping at ``drift_dps`` (between the still and sweep thresholds)."""
    rng = np.random.default_rng(seed)
    one = np.r_[0.5 * (1 - np.cos(np.pi * np.arange(int(rise_s * fs)) / max(rise_s * fs, 1))),
                np.ones(int(hold_s * fs)),
                0.5 * (1 + np.cos(np.pi * np.arange(int(rise_s * fs)) / max(rise_s * fs, 1)))]
    gap = np.zeros(int(rest_s * fs))
    shape = np.concatenate([gap] + [np.r_[one, gap] for _ in range(k)])
    n = shape.size
    t = np.arange(n) / fs
    zero = zero_drift_frac * amp * t / max(t[-1], 1e-9)
    torque = amp * shape + zero + noise_frac * amp * rng.standard_normal(n)
    # the arm creeps one way during each contraction and back during the rest
    vel_dps = np.where(shape > 0, drift_dps, -drift_dps) + 0.05 * rng.standard_normal(n)
    return t, vel_dps * DEG, torque


@settings(max_examples=60, deadline=None)
@given(k=st.integers(1, 8), hold_s=st.floats(0.3, 4.0), rest_s=st.floats(0.25, 3.0),
       rise_s=st.floats(0.05, 0.5), fs=st.sampled_from([50.0, 100.0, 256.0, 1000.0, 2000.0]),
       amp=st.floats(20.0, 300.0), noise_frac=st.floats(0.0, 0.02),
       drift_dps=st.floats(0.0, SWEEP_MIN_TOP_DPS - 0.5), zero_drift_frac=st.floats(-0.03, 0.03),
       seed=st.integers(0, 2 ** 16))
def test_every_contraction_is_found_once(k, hold_s, rest_s, rise_s, fs, amp, noise_frac,
                                         drift_dps, zero_drift_frac, seed):
    t, vel, c = contractions(k, hold_s, rest_s, rise_s, fs, amp, noise_frac, drift_dps,
                             zero_drift_frac, seed)
    seg = segment(t, vel, c, {}, noise_nm=noise_frac * amp)
    assert seg.n_movements == k
    assert set(seg.kind) == {"iso"} and seg.n_repetitions == k
    # each contraction holds its own plateau: one movement per raised-cosine
    assert np.all(np.diff(seg.starts) > (hold_s + rise_s) * fs * 0.9)


@settings(max_examples=40, deadline=None)
@given(k=st.integers(2, 6), hold_s=st.floats(0.4, 3.0), fs=st.sampled_from([100.0, 1000.0]),
       dip=st.floats(0.0, 0.4), seed=st.integers(0, 999))
def test_contractions_run_together_are_split_at_the_dip(k, hold_s, fs, dip, seed):
    # no rest between contractions: the torque falls to `dip` of the plateau and rises again
    t, vel, c = contractions(k, hold_s, 0.0, 0.2, fs, 100.0, 0.003, 1.0, 0.0, seed)
    c = np.where(c < dip * 100.0, dip * 100.0, c)
    c[: int(0.5 * fs)] = 0.0  # a rest before the first
    c[-int(0.5 * fs):] = 0.0  # and after the last
    seg = segment(t, vel, c, {})
    assert seg.n_movements == k


@settings(max_examples=25, deadline=None)
@given(n_angles=st.integers(1, 4), reps=st.integers(1, 3), hold_s=st.floats(0.3, 3.0),
       rest_s=st.floats(0.3, 2.0), rise_s=st.floats(0.05, 0.5),
       fs=st.sampled_from([100.0, 256.0, 1000.0]), noise_nm=st.floats(0.0, 1.5),
       torque=st.floats(30.0, 250.0), seed=st.integers(0, 999))
def test_simulated_isometric_sessions(n_angles, reps, hold_s, rest_s, rise_s, fs, noise_nm,
                                      torque, seed):
    spec = SimulationSpec(protocol="isometric", n_angles=n_angles, reps=reps, hold_s=hold_s,
                          rest_s=rest_s, rise_s=rise_s, fs_hz=fs, noise_nm=noise_nm,
                          torques_nm=[torque], seed=seed)
    df = simulate_session(Model("offset", E=0.05, phi_deg=90.0), spec)
    t = df["time_s"].to_numpy()
    vel = df["velocity_deg_s"].to_numpy() * DEG
    for c in (df["torque_nm"].to_numpy(), df["reference_torque_nm"].to_numpy()):
        seg = segment(t, vel, c, {}, noise_nm=noise_nm)
        assert seg.n_movements == n_angles * reps
        assert set(seg.kind) == {"iso"}


@settings(max_examples=25, deadline=None)
@given(reps=st.integers(1, 6), speed=st.sampled_from([30.0, 60.0, 180.0, 300.0]),
       fs=st.sampled_from([100.0, 256.0, 1000.0]), noise_nm=st.floats(0.0, 1.5),
       contraction=st.sampled_from(["fixed", "concentric", "eccentric"]),
       seed=st.integers(0, 999))
def test_simulated_isokinetic_repetitions_from_the_motion(reps, speed, fs, noise_nm,
                                                          contraction, seed):
    spec = SimulationSpec(protocol="isokinetic", speeds_dps=[speed], torques_nm=[80.0],
                          reps=reps, fs_hz=fs, noise_nm=noise_nm, contraction=contraction,
                          seed=seed)
    df = simulate_session(Model("offset", E=0.05, phi_deg=90.0), spec)
    seg = segment(df["time_s"].to_numpy(), df["velocity_deg_s"].to_numpy() * DEG,
                  df["reference_torque_nm"].to_numpy(), {}, noise_nm=noise_nm)
    assert seg.n_repetitions == reps and seg.n_movements == 2 * reps


finite = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(n=st.integers(0, 80), fs=st.sampled_from([1.0, 100.0, 1000.0]),
       data=st.data())
def test_never_raises_on_any_short_input(n, fs, data):
    vel = data.draw(hnp.arrays(float, n, elements=st.one_of(finite, st.just(0.0),
                                                             st.floats(STILL_DPS, SWEEP_MIN_TOP_DPS))))
    c = data.draw(hnp.arrays(float, n, elements=st.one_of(finite, st.just(0.0))))
    seg = segment(np.arange(n) / fs, vel * DEG, c, {})
    assert seg.phase.size == n and seg.movement.size == n
    assert np.all((seg.starts >= 0) & (seg.stops <= n) & (seg.starts < seg.stops))


def test_a_creeping_hold_with_noisy_torque_does_not_raise():
    # the hold creeps at 3.5 °/s, between the still (2) and sweep (5) thresholds
    fs = 100.0
    t = np.arange(800) / fs
    vel = np.full(t.size, 3.5) * DEG
    c = np.where((t > 1) & (t < 6), 120.0, 0.0) + 0.5 * np.sin(37 * t)
    seg = segment(t, vel, c, {}, noise_nm=0.3)
    assert seg.n_movements == 1 and seg.kind[0] == "iso"


def test_rate_of_torque_development_of_a_ramp():
    # a linear rise of 1000 N·m/s from the onset: every RFD window reads 1000, peak at 0.3 s
    fs = 1000.0
    t = np.arange(1000) / fs
    c = np.clip((t - 0.1) * 1000.0, 0.0, 300.0)
    out = contraction_timing(t, c, np.array([100]), np.array([900]), np.array([1]))
    for key in ("rfd_0_50_nm_s", "rfd_0_100_nm_s", "rfd_0_200_nm_s"):
        assert out[key][0] == pytest.approx(1000.0, rel=1e-6)
    assert out["time_to_peak_s"][0] == pytest.approx(0.3, abs=1.5 / fs)
