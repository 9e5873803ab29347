"""The per-movement table of a correction: every outcome raw and corrected, with bounds.

First-order bounds of peak torque, angle of peak, work, power and the cw/ccw ratios,
from the same perturbed evaluations as the per-sample bounds
(:mod:`isocorrect.correct.uncertainty`) plus the sensor noise: at the peak sample, and
over a movement with the noise's correlation length; and at the peak the noise of the
arm's acceleration where an effect uses it (:func:`~isocorrect.correct.uncertainty.acceleration_variance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isocorrect.correct.montecarlo import monte_carlo_bounds
from isocorrect.correct.outcomes import peak_angle_noise_sd, ratios
from isocorrect.segment import majority_phases
from isocorrect.correct.uncertainty import (Uncertainty, nonlinearity_index, propagate,
                                            use_monte_carlo)

#: Integrated correlation length of the sensor noise for the noise part of the work bound
#: when none is measured, samples (5 ≈ noise filtered near fs/10); the pipeline
#: measures it from the data (:func:`isocorrect.signal.noise.noise_correlation_samples`).
NOISE_CORRELATION_SAMPLES = 5.0


def _majority_phases(seg) -> np.ndarray:
    """Most frequent of con/ecc/iso among each movement's samples (``passive`` if none)."""
    if seg.movement_phase is not None:
        return np.asarray(seg.movement_phase, dtype=str)
    return majority_phases(seg.phase, seg.movement, seg.n_movements)


def _outcome_sds(seg, cor_o, pert_o, hs, cov, gain, noise, beta, tau, accel_var=0.0):
    """SDs of peak torque, work, power and angle of peak, one each per movement."""
    k = seg.n_movements
    keys = ("peak_nm", "peak_angle_deg", "work_j", "power_w")
    d = {key: [(po[key] - cor_o[key]) / h for po, h in zip(pert_o, hs)] for key in keys}
    pidx = cor_o["peak_index"]
    var_peak = (propagate(d["peak_nm"], cov) + (gain[pidx] * noise) ** 2
                + _at(accel_var, pidx) if k else np.zeros(0))
    # noise in the work: σ_n √(τ Σ (∂C/∂R Δβ)²), τ the noise's integrated correlation length
    # (samples, from the data: signal.noise.noise_correlation_samples)
    tau = (NOISE_CORRELATION_SAMPLES if tau is None else float(tau)) if noise > 0 else 1.0
    active = seg.active
    same = (seg.movement[1:] == seg.movement[:-1]) & active[1:] & active[:-1]
    incr = np.where(same, (gain[1:] * np.diff(beta)) ** 2, 0.0)
    cum = np.concatenate(([0.0], np.cumsum(incr)))
    w_noise = noise * np.sqrt(tau * (cum[seg.stops - 1] - cum[seg.starts])) if k else np.zeros(0)
    var_work = propagate(d["work_j"], cov) + w_noise ** 2 if k else np.zeros(0)
    dur = cor_o["duration_s"]
    with np.errstate(invalid="ignore", divide="ignore"):
        var_power = propagate(d["power_w"], cov) + (w_noise / np.where(dur > 0, dur, np.nan)) ** 2
    # noise: the slope noise of the smoothed curve at the peak over its curvature
    angle_noise = (peak_angle_noise_sd(seg, beta, cor_o["peak_smooth_nm"], pidx,
                                       cor_o["peak_window_n"], np.abs(gain[pidx]) * noise)
                   if k and noise > 0 and "peak_smooth_nm" in cor_o else np.zeros(k))
    var_angle = propagate(d["peak_angle_deg"], cov) + angle_noise ** 2 if k else np.zeros(0)
    return np.sqrt(var_peak), np.sqrt(var_work), np.sqrt(var_power), np.sqrt(var_angle)


def _at(var, idx):
    """A per-sample variance (or a scalar) at the samples ``idx``."""
    return np.asarray(var)[idx] if np.ndim(var) else float(var)


def _movement_columns(seg, t) -> dict:
    """The columns that describe each movement: numbers, kind, directions, phase, speeds."""
    k = seg.n_movements
    return {
        "rep": seg.movement_rep,
        "movement": np.arange(1, k + 1),
        "kind": seg.kind,
        "torque_direction": np.where(seg.direction > 0, "ccw", "cw"),
        "motion_direction": (np.where(seg.motion > 0, "ccw", np.where(seg.motion < 0, "cw",
                                                                       "still"))
                             if seg.motion is not None else np.full(k, "")),
        "phase": _majority_phases(seg),
        "mode": seg.mode if seg.mode is not None else np.full(k, ""),
        "speed_dps": seg.target_speed_dps,
        "measured_speed_dps": (seg.measured_speed_dps if seg.measured_speed_dps is not None
                               else seg.target_speed_dps),
        "programmed_speed_dps": (seg.programmed_speed_dps
                                 if seg.programmed_speed_dps is not None else np.zeros(k)),
        "start_s": t[seg.starts] if k else np.zeros(0),
        "end_s": t[seg.stops - 1] if k else np.zeros(0),
        "after_set": (np.asarray(seg.after_set, bool) if seg.after_set is not None
                      else np.zeros(k, bool)),
    }


def _bounded(name: str, unit: str, value, half_width) -> dict:
    """The value and its bounds as columns ``NAME_UNIT``, ``NAME_lo_UNIT``, ``NAME_hi_UNIT``."""
    return {f"{name}{unit}": value, f"{name}_lo{unit}": value - half_width,
            f"{name}_hi{unit}": value + half_width}


def rep_table(seg, raw_o, cor_o, pert_o, hs, cov, gain, noise, z, t, beta, tau=None,
              accel_var=0.0):
    """The per-movement table with first-order bounds, and the cw/ccw ratio rows.

    Parameters
    ----------
    seg : Segmentation
    raw_o, cor_o : dict
        :func:`isocorrect.correct.outcomes.outcomes` of the reading over α and of the
        corrected torque over β.
    pert_o : list of dict
        The corrected outcomes of each perturbed model, at the base peak samples.
    hs : list of float
        The perturbation steps; ``cov`` their parameters' covariance.
    gain : ndarray
        ∂C/∂R per sample; ``noise`` the sensor-noise SD, N·m; ``z`` the normal quantile.
    t, beta : ndarray
        Sample times, s, and the limb angle, rad.
    tau : float, optional
        The noise's correlation length, samples (default
        :data:`NOISE_CORRELATION_SAMPLES`).
    accel_var : ndarray or float
        Var C per sample from the noise of α̈, N·m² (0: none uses it).

    Returns
    -------
    (dict of ndarray, list of dict)
        The columns (one value per movement) and the ratio rows (:func:`ratio_table`).
    """
    k = seg.n_movements
    sp, sw, spw, s_angle = _outcome_sds(seg, cor_o, pert_o, hs, cov, gain, noise, beta, tau,
                                        accel_var)
    rows = _movement_columns(seg, t) | {
        # the peaks as vendor reports give them (the largest sample); the smoothed
        # estimator, which the bounds are built on, under its own name
        "peak_torque_raw_nm": raw_o["peak_max_nm"],
        "peak_torque_raw_max_nm": raw_o["peak_max_nm"],
        "peak_torque_raw_smoothed_nm": raw_o["peak_nm"],
        "peak_torque_nm": cor_o["peak_max_nm"],
        "peak_torque_smoothed_nm": cor_o["peak_nm"],
        "peak_torque_lo_nm": cor_o["peak_nm"] - z * sp,
        "peak_torque_hi_nm": cor_o["peak_nm"] + z * sp,
        "angle_of_peak_raw_deg": raw_o["peak_angle_deg"],
        "angle_of_peak_limb_deg": cor_o["peak_angle_deg"],
        "angle_of_peak_sd_deg": s_angle,
        "work_raw_j": raw_o["work_j"],
        **_bounded("work", "_j", cor_o["work_j"], z * sw),
        "power_raw_w": raw_o["power_w"],
        **_bounded("power", "_w", cor_o["power_w"], z * spw),
        **{key: cor_o[key] for key in cor_o if key.startswith(("time_to_peak", "rfd_"))},
        "time_to_peak_raw_s": raw_o.get("time_to_peak_s", np.full(k, np.nan)),
        "acceleration_time_s": cor_o.get("acceleration_time_s", np.full(k, np.nan)),
    }
    rows = {key: (np.broadcast_to(np.asarray(v), (k,)).copy() if np.ndim(v) == 0
                  else np.asarray(v)) for key, v in rows.items()}
    return rows, ratio_table(seg, raw_o, cor_o, pert_o, hs, cov, gain, noise, z, accel_var)


def ratio_table(seg, raw_o, cor_o, pert_o, hs, cov, gain, noise, z,
                accel_var=0.0) -> list[dict]:
    """cw/ccw peak ratios, raw and corrected, with first-order bounds.

    Parameters
    ----------
    As :func:`rep_table`.

    Returns
    -------
    list of dict
        ``speed_dps``, ``ratio_cw_ccw_raw``, ``ratio_cw_ccw``, ``lo``, ``hi``,
        ``cw_phase``, ``ccw_phase``.
    """
    pidx = cor_o["peak_index"]
    ratio_rows = []
    raw_r = {(r_["speed_dps"], r_["cw_phase"], r_["ccw_phase"]): r_
             for r_ in ratios(seg, raw_o["peak_nm"])}
    for rr in ratios(seg, cor_o["peak_nm"]):
        i, j = rr["cw_index"], rr["ccw_index"]
        ratio = rr["ratio"]
        dr = [((po["peak_nm"][i] / po["peak_nm"][j]) - ratio) / h for po, h in zip(pert_o, hs)]
        # noise: relative errors of the two peaks add in quadrature
        sd_i = math.sqrt((gain[pidx[i]] * noise) ** 2 + _at(accel_var, pidx[i]))
        sd_j = math.sqrt((gain[pidx[j]] * noise) ** 2 + _at(accel_var, pidx[j]))
        rel = math.hypot(sd_i / max(rr["cw_peak_nm"], 1e-12),
                         sd_j / max(rr["ccw_peak_nm"], 1e-12))
        v = float(propagate([np.asarray(x) for x in dr], cov)) if dr else 0.0
        s = math.sqrt(v + (ratio * rel) ** 2)
        raw = raw_r.get((rr["speed_dps"], rr["cw_phase"], rr["ccw_phase"]),
                        {}).get("ratio", float("nan"))
        ratio_rows.append({"speed_dps": rr["speed_dps"], "ratio_cw_ccw_raw": raw,
                           "ratio_cw_ccw": ratio, "lo": ratio - z * s, "hi": ratio + z * s,
                           "cw_phase": rr["cw_phase"], "ccw_phase": rr["ccw_phase"]})
    return ratio_rows


@dataclass
class Table:
    """The per-movement table, its ratio rows and the Monte Carlo record, if any."""

    columns: dict
    ratios: list
    mc: dict | None
    nonlinearity: float
    variation: list = field(default_factory=list)


def bounded_table(model, unc: Uncertainty, kin, r, t, seg, c, beta, gain, noise, tau,
                  raw_o, cor_o, pert_o, hs, sm, accel_var=0.0) -> Table:
    """The per-movement table with first-order bounds; Monte Carlo bounds instead when
    (E, φ) or the limb are poorly known (first order misses the curvature).

    Parameters are those of :func:`rep_table` and
    :func:`isocorrect.correct.montecarlo.monte_carlo_bounds` (``c``: the corrected
    torque, N·m; ``sm``: the peak smooths).

    Returns
    -------
    Table
    """
    z = unc.z
    cols, ratio_rows = rep_table(seg, raw_o, cor_o, pert_o, hs, unc.cov, gain, noise, z, t,
                                 beta, tau=tau, accel_var=accel_var)
    mc, nonlin = None, (nonlinearity_index(model, unc) if unc.names else 0.0)
    if use_monte_carlo(model, unc):
        noise_cols, noise_ratios = rep_table(seg, raw_o, cor_o, pert_o, hs, 0.0 * unc.cov,
                                             gain, noise, z, t, beta, tau=tau,
                                             accel_var=accel_var)
        mc = monte_carlo_bounds(model, unc, kin, r, t, seg, c,
                                np.sqrt((gain * noise) ** 2 + accel_var),
                                noise_cols, noise_ratios, smooth=sm)
        cols.update(mc["rep_columns"])
        for row, (lo_r, hi_r) in zip(ratio_rows, mc["ratio_bounds"]):
            row["lo"], row["hi"] = lo_r, hi_r
    # the bounds are built on the smoothed peak and bound the true peak; the recorded peak
    # lies within them too: raising the upper bound to it only widens the interval (one
    # side), so the coverage of the true peak stays at least the level (docs/segmentation.md)
    cols["peak_torque_hi_nm"] = np.maximum(cols["peak_torque_hi_nm"], cols["peak_torque_nm"])
    return Table(cols, ratio_rows, mc, nonlin)


def claim_no_bounds(table: Table, n_movements: int) -> None:
    """Nothing the bounds could cover: the table's bounds become NaN."""
    for key in ("peak_torque_lo_nm", "peak_torque_hi_nm", "work_lo_j", "work_hi_j",
                "power_lo_w", "power_hi_w"):
        table.columns[key] = np.full(n_movements, np.nan)
    for row in table.ratios:
        row["lo"] = row["hi"] = float("nan")


__all__ = ["rep_table", "ratio_table", "NOISE_CORRELATION_SAMPLES", "Table", "bounded_table",
           "claim_no_bounds"]
