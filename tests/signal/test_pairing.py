"""Differences between repetitions (isocorrect.signal.pairing) against a loop over the pairs.

The vectorised pairing gives, bit for bit, the series of a plain loop that pairs one
repetition with the next, sample by sample, by sorting and searching as the earlier release
did (``_loop_pairing`` below): on generated sessions with ties in the angle (a quantised
encoder), unpaired reading samples (NaN), a NaN angle, condition labels that are NaN or
text, holds, and tolerances of any size. Independently of any implementation, the SD it
gives recovers a known white noise, the systematic torque (any curve of the angle)
cancels, and rests (repetition 0) and holds at other angles never pair.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect.signal.pairing import (MIN_FLOOR_NM, label_codes, repeat_sd,
                                       repetition_differences, run_index)
from isocorrect.signal.stats import robust_sd


# -- the reference: one pair at a time, as the pairing was first written ------------------

def _nearest(ra, rb, ka, kb, tol):
    order = np.argsort(ka, kind="stable")
    ks = ka[order]
    pos = np.clip(np.searchsorted(ks, kb), 1, ks.size - 1)
    pick = np.where(np.abs(kb - ks[pos - 1]) <= np.abs(ks[pos] - kb), pos - 1, pos)
    ok = np.abs(ks[pick] - kb) <= tol
    if np.count_nonzero(ok) < 3:
        return None
    dd = rb[ok] - ra[order[pick[ok]]]
    return dd[np.isfinite(dd)]


def _loop_pairing(r, a, direction, t, condition, rep, tol):
    n = r.size
    cond = np.zeros(n) if condition is None else label_codes(condition)
    repc = np.zeros(n) if rep is None else label_codes(rep)
    if tol is None:
        moving = direction != 0
        steps = np.abs(np.diff(a))[moving[1:] & moving[:-1]]
        tol = max(0.5 * math.pi / 180, float(np.median(steps)) if steps.size else 0.0)
    run = run_index(np.column_stack([cond, repc, direction]))
    starts = np.flatnonzero(np.concatenate([[True], run[1:] != run[:-1]]))
    ends = np.concatenate([starts[1:], [n]])
    run_cond, run_rep, run_dir = cond[starts], repc[starts], direction[starts]
    ordinal = np.zeros(starts.size, dtype=int)
    if rep is not None:
        new_rep = np.concatenate([[True], (run_rep[1:] != run_rep[:-1])
                                  | (run_cond[1:] != run_cond[:-1])])
        grp = np.cumsum(new_rep)
        ordinal = np.arange(starts.size) - np.flatnonzero(new_rep)[grp - 1]
    else:
        ordinal = ordinal.astype(float)
        for i in np.flatnonzero(run_dir == 0):
            mean = float(np.mean(a[starts[i]:ends[i]]))  # (the first version raised on NaN)
            ordinal[i] = round(mean / (math.pi / 180)) if math.isfinite(mean) else math.nan
    rep_zero = 0.0 if (rep is not None and np.asarray(rep).dtype.kind in "fiub") else None
    groups: dict[tuple, list[int]] = {}
    for i in range(starts.size):
        if rep is not None and run_rep[i] == rep_zero:
            continue
        groups.setdefault((run_cond[i], run_dir[i], ordinal[i]), []).append(i)
    diffs = []
    dt = float(np.median(np.diff(t)))
    for (_, d, _), members in groups.items():
        for i, j in zip(members[:-1], members[1:]):
            sa, ea, sb, eb = starts[i], ends[i], starts[j], ends[j]
            if ea - sa < 3 or eb - sb < 3:
                continue
            if d != 0:
                ka, kb, tl = a[sa:ea], a[sb:eb], tol
            else:
                ka, kb, tl = t[sa:ea] - t[sa], t[sb:eb] - t[sb], 0.5 * dt
                if abs(float(np.mean(a[sa:ea]) - np.mean(a[sb:eb]))) > tol:
                    continue
            dd = _nearest(r[sa:ea], r[sb:eb], ka, kb, tl)
            if dd is not None and dd.size:
                diffs.append(dd)
    return diffs


# -- generated sessions ------------------------------------------------------------------

def _session(seed: int, sets: int, reps: int, hold: bool, quantum_deg: float, noise: float,
             samples: tuple[int, int] = (12, 40)):
    """Angle, direction, time, set and rep of a few sets of up-and-back repetitions whose
    lengths and ranges differ a little, with still stretches (holds) between movements."""
    rng = np.random.default_rng(seed)
    a, d, s, k = [], [], [], []
    for set_no in range(1, sets + 1):
        for rep_no in range(1, reps + 1):
            for sign in (1, -1):
                m = int(rng.integers(*samples))
                lo, hi = -1.5 + 0.05 * rng.random(), -0.2 - 0.05 * rng.random()
                sweep = np.linspace(lo, hi, m) if sign > 0 else np.linspace(hi, lo, m)
                a.append(sweep), d.append(np.full(m, sign))
                s.append(np.full(m, set_no)), k.append(np.full(m, rep_no))
                if hold:
                    h = int(rng.integers(0, 12))
                    a.append(np.full(h, sweep[-1])), d.append(np.zeros(h, int))
                    s.append(np.full(h, set_no)), k.append(np.full(h, rep_no))
        rest = int(rng.integers(3, 10))
        a.append(np.full(rest, -1.5)), d.append(np.zeros(rest, int))
        s.append(np.full(rest, set_no)), k.append(np.zeros(rest, int))
    a = np.concatenate(a)
    if quantum_deg:
        a = np.round(a / np.radians(quantum_deg)) * np.radians(quantum_deg)
    t = 0.01 * np.arange(a.size)
    r = 40.0 * np.sin(2 * a) + 5.0 * np.cos(a) + noise * rng.standard_normal(a.size)
    return r, a, np.concatenate(d).astype(int), t, np.concatenate(s), np.concatenate(k)


def _assert_same(r, a, d, t, cond, rep, tol):
    want = _loop_pairing(r, a, d, t, cond, rep, tol)
    got = repetition_differences(r, a, d, t, condition=cond, rep=rep, angle_tol_rad=tol)
    ref = repeat_sd(want)
    if ref is None:
        assert got is None
        return
    assert got is not None
    assert len(got.differences) == len(want)
    for x, y in zip(got.differences, want):
        assert x.tobytes() == y.tobytes()
    assert (got.sd_nm, got.n_used, got.dropped) == (ref.sd_nm, ref.n_used, ref.dropped)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), sets=st.integers(1, 3), reps=st.integers(1, 5),
       hold=st.booleans(), quantum_deg=st.sampled_from([0.0, 0.1, 1.0, 3.0]),
       noise=st.sampled_from([0.0, 0.3]), tol=st.sampled_from([None, 0.001, 0.05, 1.0]),
       labels=st.sampled_from(["numbers", "text", "none", "set only", "nan set"]),
       gaps=st.booleans())
def test_the_vectorised_pairing_is_the_loop_bit_for_bit(seed, sets, reps, hold, quantum_deg,
                                                        noise, tol, labels, gaps):
    r, a, d, t, s, k = _session(seed, sets, reps, hold, quantum_deg, noise)
    if gaps:  # residual samples without a value, and an angle the encoder lost
        r = r.copy()
        r[seed % 7::9] = np.nan
        a = a.copy()
        a[seed % 5::37] = np.nan
    cond, rep = {"numbers": (s, k), "text": (np.array([f"set {x}" for x in s]),
                                             np.array([f"rep {x}" for x in k])),
                 "none": (None, None), "set only": (s, None),
                 "nan set": (np.where(np.arange(s.size) < s.size // 3, np.nan, s), k)}[labels]
    _assert_same(r, a, d, t, cond, rep, tol)


def test_white_noise_is_recovered_and_the_torque_cancels():
    r, a, d, t, s, k = _session(3, 2, 8, True, 0.0, 0.0, samples=(400, 420))
    rng = np.random.default_rng(7)
    curve = repetition_differences(r, a, d, t, condition=s, rep=k)
    noisy = repetition_differences(r + 0.4 * rng.standard_normal(r.size), a, d, t,
                                   condition=s, rep=k)
    # the torque curve alone nearly cancels (samples a fraction of a step apart), the
    # noise stays
    assert curve.sd_nm < 0.1 * noisy.sd_nm
    assert noisy.sd_nm == pytest.approx(0.4, rel=0.12)
    assert noisy.floor_sd_nm == noisy.sd_nm


def test_rests_and_holds_at_other_angles_never_pair():
    n = 200
    t = 0.01 * np.arange(n)
    a = np.where(np.arange(n) < 100, 0.2, 0.9)  # two holds, far apart
    r = np.where(np.arange(n) < 100, 10.0, 50.0)
    d = np.zeros(n, int)
    assert repetition_differences(r, a, d, t) is None  # no repetition labels: by angle
    rep = np.where(np.arange(n) < 100, 1, 2)
    assert repetition_differences(r, a, d, t, rep=np.zeros(n)) is None  # all rest
    # the same holds labelled as repetitions 1 and 2 are 0.7 rad apart: not paired
    assert repetition_differences(r, a, d, t, rep=rep) is None


def test_a_noise_free_run_reports_the_numerical_floor():
    r, a, d, t, s, k = _session(5, 1, 4, False, 0.0, 0.0)
    flat = np.full(r.size, 12.5)
    rd = repetition_differences(flat, a, d, t, condition=s, rep=k)
    assert rd.sd_nm == 0.0 and rd.floor_sd_nm == MIN_FLOOR_NM


def test_mismatched_pairs_are_dropped_as_outliers():
    rng = np.random.default_rng(2)
    diffs = [rng.standard_normal(200), np.array([0.1, 40.0, -0.3, 55.0])]
    rd = repeat_sd(diffs)
    assert rd.dropped == 2 and rd.n_used == 202
    allv = np.concatenate(diffs)
    kept = allv[np.abs(allv) <= 5 * robust_sd(allv)]
    assert rd.sd_nm == math.sqrt(float(np.mean(kept ** 2)) / 2)


def test_too_few_samples_give_nothing():
    assert repetition_differences(np.ones(5), np.zeros(5), np.zeros(5, int),
                                  np.arange(5.0)) is None
    assert repeat_sd([np.ones(19)]) is None
