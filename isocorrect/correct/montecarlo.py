"""Monte Carlo error bounds (JCGM 101), for when first order is not enough.

All uncertain parameters and the sensor noise are drawn jointly (scrambled Sobol points
with a fixed seed, so the same input gives the same bounds); each draw is corrected
exactly and its movement outcomes taken on its own curve; the bounds are the
probabilistically symmetric interval of the draws. The session is cut into blocks that
never split a movement, so memory stays bounded. See ``docs/physics.md`` (error bounds).

References
----------
JCGM 101:2008, Supplement 1 to the GUM — Propagation of distributions using a Monte
Carlo method, §7. Owen, A. B. (1998). Scrambling Sobol' and Niederreiter–Xing points.
J. Complexity 14, 466–489.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from isocorrect.correct import outcomes as _outcomes
from isocorrect.correct.uncertainty import (NONLINEAR_THRESHOLD, Uncertainty,
                                            nonlinearity_index)
from isocorrect.errors import ParameterError
from isocorrect.physics.kinematics import Kinematics

#: Monte Carlo draws (a power of two: scrambled Sobol points).
MC_DRAWS = 256
#: Seed of the scrambling: fixed, so the same input gives the same bounds.
MC_SEED = 20080901
#: Samples per block in the Monte Carlo (memory: MC_DRAWS × this many single-precision
#: values per block; blocks are cut between movements).
MC_BLOCK_SAMPLES = 32_768


def _sobol_normal(d: int, n: int, seed: int) -> np.ndarray:
    """``n`` × ``d`` standard-normal points: scrambled Sobol mapped by the normal quantile."""
    # scipy.stats takes a while to import: only a Monte Carlo run needs it
    from scipy.special import ndtri
    from scipy.stats import qmc

    try:
        eng = qmc.Sobol(d, scramble=True, rng=seed)
    except TypeError:  # scipy < 1.15
        eng = qmc.Sobol(d, scramble=True, seed=seed)
    m = max(1, int(math.ceil(math.log2(max(n, 2)))))
    u = eng.random_base2(m)[:n]
    return ndtri(np.clip(u, 1e-12, 1.0 - 1e-12))


def parameter_draws(model, unc: Uncertainty, n_draws: int = MC_DRAWS,
                    seed: int = MC_SEED) -> list[dict[str, float]]:
    """Parameter values drawn jointly from N(θ̂, Σ), as keyword dicts for ``with_params``.

    θ = θ̂ + L z, z from :func:`_sobol_normal`, L = U √Λ from the eigen-decomposition
    Σ = U Λ Uᵀ (semi-definite covariances allowed). A draw with E < 0 becomes
    (−E, φ + 180°), the same offset; every value is then kept inside its
    parameter's bounds (E below 1).

    Raises
    ------
    ParameterError
        An uncertainty for a parameter not in the model.
    """
    return _draws(model, unc, n_draws, seed)[0]


def _draws(model, unc: Uncertainty, n_draws: int, seed: int):
    """The parameter values of :func:`parameter_draws` and the noise normals ε_j."""
    specs = model.parameter_specs()
    for name in unc.names:
        if name not in specs:
            raise ParameterError(
                f"an uncertainty is given for {name!r}, which is not a parameter of the model "
                f"{model.spec}")
    k = len(unc.names)
    zs = _sobol_normal(k + 1, n_draws, seed)  # the last column: the sensor noise
    if k == 0:
        return [{} for _ in range(n_draws)], zs[:, k]
    w, u = np.linalg.eigh(unc.cov)
    root = u * np.sqrt(np.maximum(w, 0.0))
    centre = np.array([float(model.params[nm]) for nm in unc.names])
    theta = centre + zs[:, :k] @ root.T
    cols = {nm: theta[:, i].copy() for i, nm in enumerate(unc.names)}
    if "E" in cols:
        neg = cols["E"] < 0
        if np.any(neg):
            phi = cols.get("phi_deg", np.full(n_draws, float(model.params["phi_deg"])))
            cols["E"] = np.abs(cols["E"])
            cols["phi_deg"] = np.where(neg, phi + 180.0, phi)
    for nm, v in cols.items():
        lo, hi = specs[nm].bounds
        if nm == "E" or getattr(specs[nm], "upper_open", False):
            hi = (min(hi, 1.0) if nm == "E" else hi) - 1e-6 * max(1.0, abs(hi))
        cols[nm] = np.clip(v, lo, hi)
    keys = list(cols)
    return [{nm: float(cols[nm][j]) for nm in keys} for j in range(n_draws)], zs[:, k]


def drawn_models(model, unc: Uncertainty, n_draws: int = MC_DRAWS, seed: int = MC_SEED) -> list:
    """One model per draw of :func:`parameter_draws`."""
    return [model.with_params(**p) for p in parameter_draws(model, unc, n_draws, seed)]


def _sample_blocks(seg, n: int, block_samples: int, halo: int) -> list[tuple[int, int]]:
    """Contiguous sample ranges [a, b) covering 0..n, none cutting through a movement.

    Each range holds about ``block_samples`` samples (at least half that, more
    where one movement is longer); a single range when ``n`` is not larger.
    """
    size = max(int(block_samples), 4 * halo + 4)
    if n <= size:
        return [(0, n)]
    starts = np.asarray(seg.starts, dtype=np.int64)
    stops = np.asarray(seg.stops, dtype=np.int64)
    out, a = [], 0
    while a < n:
        p = a + size
        if p >= n - size // 2:
            p = n
        else:
            i = int(np.searchsorted(stops, p, side="right"))  # first movement ending after p
            if i < starts.size and starts[i] < p:  # it spans p: cut before or after it
                p = int(starts[i]) if starts[i] - a >= size // 2 else int(stops[i])
                if n - p < size // 2:
                    p = n
        out.append((a, p))
        a = p
    return out


def _sub_segmentation(seg, a: int, b: int, m0: int, m1: int):
    """The segmentation of samples [a, b) keeping movements m0..m1−1 (0-based) only.

    Per-sample arrays are sliced, per-movement arrays cut to the kept
    movements, their sample ranges shifted; samples of other movements (the
    margins of a block) become "outside any movement".
    """
    n, k = seg.movement.size, seg.n_movements
    changes = {}
    for f in dataclasses.fields(seg):
        v = getattr(seg, f.name)
        if f.name in ("movement", "starts", "stops") or not isinstance(v, np.ndarray) or v.ndim == 0:
            continue
        if v.shape[0] == n:
            changes[f.name] = v[a:b]
        elif v.shape[0] == k:
            changes[f.name] = v[m0:m1]
    mov = seg.movement[a:b]
    changes["movement"] = np.where((mov > m0) & (mov <= m1), mov - m0, 0)
    changes["starts"] = seg.starts[m0:m1] - a
    changes["stops"] = seg.stops[m0:m1] - a
    return dataclasses.replace(seg, **changes)


def _interval_of_deviations(dev, central, level: float):
    """Bounds from draws given as deviations ``d_j = y_j − central`` (shape (N, m)).

    Quantiles as :func:`numpy.quantile` (linear between order statistics) of
    the deviations, sorted in single precision (their size, not the torque's,
    sets the rounding: 10⁻⁷ of the spread), added back to ``central``; NaN
    where a draw is not finite.
    """
    d = np.asarray(dev)
    central = np.asarray(central, dtype=float)
    nd = d.shape[0]
    sd = np.std(d, axis=0, dtype=np.float64)
    s = np.ascontiguousarray(d.T, dtype=np.float32)
    s.sort(axis=1)
    bounds = []
    for q in ((1.0 - level) / 2.0, (1.0 + level) / 2.0):
        pos = q * (nd - 1)
        i = min(int(math.floor(pos)), nd - 1)
        f = pos - i
        j = min(i + 1, nd - 1)
        bounds.append(s[:, i].astype(np.float64) * (1.0 - f) + s[:, j].astype(np.float64) * f)
    bad = ~np.all(np.isfinite(d), axis=0)
    lo = central + np.minimum(bounds[0], 0.0)
    hi = central + np.maximum(bounds[1], 0.0)
    if np.any(bad):
        lo, hi, sd = (np.where(bad, np.nan, x) for x in (lo, hi, sd))
    return lo, hi, sd


def interval_from_draws(central, draws, level: float, noise_sd=0.0, noise_normals=None):
    """Bounds from Monte Carlo draws: the (1 ∓ level)/2 quantiles of y_j = x_j + σ ε_j.

    Parameters
    ----------
    central : ndarray, shape (m,)
        Value at the stated parameters (kept inside the bounds).
    draws : ndarray, shape (N, m)
        Values x_j at the drawn parameters.
    level : float
    noise_sd : float or ndarray, shape (m,)
        SD σ of a normal noise term added to each draw (σ_n·∂C/∂R for a sample).
    noise_normals : ndarray, shape (N,), optional
        The standard normals ε_j (one per draw); needed when ``noise_sd`` is
        not zero.

    Returns
    -------
    (lo, hi, sd) : ndarray
        Quantiles of the y_j (linear between order statistics, as
        :func:`numpy.quantile`), widened to hold ``central`` if need be, and
        the SD of the y_j; NaN where a draw is not finite.

    References
    ----------
    JCGM 101:2008, §7.7 (probabilistically symmetric coverage interval).
    """
    central = np.asarray(central, dtype=float)
    y = np.asarray(draws, dtype=float)
    w = np.asarray(noise_sd, dtype=float)
    dev = y - central
    if np.any(w != 0):
        if noise_normals is None:
            raise ValueError("noise_normals are needed with a noise SD")
        dev = dev + np.asarray(noise_normals, dtype=float)[:, None] * w
    with np.errstate(invalid="ignore"):
        return _interval_of_deviations(dev, central, level)


#: Movement outcomes bounded by :func:`monte_carlo_bounds`: outcome key → (value, lo, hi) columns.
_OUTCOME_COLUMNS = {"peak_nm": ("peak_torque_smoothed_nm", "peak_torque_lo_nm", "peak_torque_hi_nm"),
                    "work_j": ("work_j", "work_lo_j", "work_hi_j"),
                    "power_w": ("power_w", "power_lo_w", "power_hi_w")}


def monte_carlo_bounds(model, unc: Uncertainty, kin, reading_nm, time_s, seg, central_nm,
                       sample_noise_sd_nm, noise_rep_columns: Mapping[str, np.ndarray],
                       noise_ratio_rows: Sequence[Mapping], *, smooth: Mapping | None = None,
                       n_draws: int = MC_DRAWS, seed: int = MC_SEED,
                       block_samples: int = MC_BLOCK_SAMPLES) -> dict:
    """Monte Carlo bounds of every sample and movement outcome (see the module notes).

    One pass per draw: the session is cut into blocks of about
    ``block_samples`` samples that never split a movement; in each block every
    draw's model is evaluated once (its inverse, and β from the same
    geometry), giving both the per-sample deviations from the central value
    (kept for all draws of the block: ``n_draws`` × ``block_samples`` single
    precision values) and the outcomes of the block's movements (evaluated
    with a margin of samples either side, so that the peak's smooth sees the
    same neighbours as over the whole file). Long sessions run two blocks at a
    time on threads.

    Parameters
    ----------
    model : Model
        At the stated parameters.
    unc : Uncertainty
    kin : Kinematics
    reading_nm, time_s : ndarray
        Reading and sample times.
    seg : Segmentation
        Movements (:func:`isocorrect.segment.segment`), kept fixed across draws.
    central_nm : ndarray
        Corrected torque at the stated parameters.
    sample_noise_sd_nm : ndarray
        σ_n·∂C/∂R per sample.
    noise_rep_columns : mapping
        The per-movement table with bounds from sensor noise alone (the
        columns of ``_OUTCOME_COLUMNS``): their distance from the value is the
        noise half-width of each outcome.
    noise_ratio_rows : sequence of dict
        cw/ccw ratio rows with noise-only ``lo``/``hi`` and the ``ratio``.
    smooth : mapping
        Peak smoothing keywords of :func:`isocorrect.correct.outcomes.outcomes`.
    n_draws, seed, block_samples
        See :data:`MC_DRAWS`, :data:`MC_SEED`, :data:`MC_BLOCK_SAMPLES`.

    Returns
    -------
    dict
        ``lo``, ``hi``, ``sd`` (per sample); ``rep_columns`` (lo/hi columns of
        the outcomes, ``angle_of_peak_sd_deg``); ``ratio_bounds`` (list of
        (lo, hi), in the order of ``noise_ratio_rows``: each draw's ratio is
        its own largest cw peak over its own largest ccw peak, among the
        movements the ratio compares); ``record`` (the method and its
        resolution, for the summary and provenance).

    References
    ----------
    JCGM 101:2008 (GUM Supplement 1), §7.
    """
    r = np.asarray(reading_nm, dtype=float)
    c = np.asarray(central_nm, dtype=float)
    smooth = dict(smooth or {})
    params, eps = _draws(model, unc, n_draws, seed)
    models = [model.with_params(**p) for p in params]
    run = _BlockRun(models, eps, kin, r, np.asarray(time_s, dtype=float), seg, c,
                    sample_noise_sd_nm, smooth, unc.level)
    blocks = (_sample_blocks(seg, r.size, block_samples, run.halo)
              if seg.movement.size == r.size and seg.n_movements != r.size else [(0, r.size)])
    if len(blocks) > 1 and r.size >= 100_000:  # independent array programs: numpy releases the GIL
        with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as ex:
            list(ex.map(lambda ab: run(*ab), blocks))
    else:
        for a, b in blocks:
            run(a, b)
    rep_columns = _outcome_bounds(run.out, noise_rep_columns, eps, unc, seg.n_movements)
    ratio_bounds = _ratio_bounds(seg, run.out["peak_nm"], noise_ratio_rows, eps, unc)
    return {"lo": run.lo, "hi": run.hi, "sd": run.sd, "rep_columns": rep_columns,
            "ratio_bounds": ratio_bounds, "record": _record(model, unc, len(models), seed)}


#: The per-movement outcomes every draw gives.
_DRAW_KEYS = ("peak_nm", "work_j", "power_w", "peak_angle_deg")


class _BlockRun:
    """One block of samples through every draw: its per-sample bounds and the outcomes
    of its movements, written into arrays shared by all blocks."""

    def __init__(self, models, eps, kin, r, t, seg, c, sample_noise_sd_nm, smooth, level):
        n, k = r.size, seg.n_movements
        self.models, self.eps, self.kin, self.r, self.t = models, eps, kin, r, t
        self.seg, self.c, self.smooth, self.level = seg, c, smooth, level
        self.halo = max(int(smooth.get("smooth_n") or 1),
                        int(smooth.get("smooth_n_iso") or 1)) // 2 + 1
        self.out = {key: np.empty((len(models), k)) for key in _DRAW_KEYS}
        self.w = np.broadcast_to(np.asarray(sample_noise_sd_nm, dtype=float), (n,))
        self.noisy = bool(np.any(self.w != 0))
        self.lo, self.hi, self.sd = np.empty(n), np.empty(n), np.empty(n)

    def _window(self, a: int, b: int):
        """The samples the block's outcomes need (with a margin), its movements, and
        the kinematics and segmentation of that window."""
        n, seg, kin = self.r.size, self.seg, self.kin
        if (a, b) == (0, n):
            return 0, n, 0, seg.n_movements, kin, seg
        ea, eb = max(0, a - self.halo), min(n, b + self.halo)
        m0, m1 = (int(x) for x in np.searchsorted(seg.starts, [a, b]))
        sub_kin = Kinematics(kin.alpha_rad[ea:eb], kin.alpha_dot_rad_s[ea:eb],
                             kin.alpha_ddot_rad_s2[ea:eb])
        return ea, eb, m0, m1, sub_kin, _sub_segmentation(seg, ea, eb, m0, m1)

    def __call__(self, a: int, b: int) -> None:
        ea, eb, m0, m1, sub_kin, sub_seg = self._window(a, b)
        r, t, c, w = self.r, self.t, self.c, self.w
        dev = np.empty((len(self.models), b - a), dtype=np.float32)
        for j, m_j in enumerate(self.models):  # per draw (each draw vectorised over samples)
            c_j, beta_j = m_j.inverse_and_limb_angle(sub_kin, r[ea:eb])
            if m1 > m0:
                o = _outcomes.outcomes(sub_seg, beta_j, c_j, t[ea:eb], **self.smooth)
                for key in _DRAW_KEYS:
                    self.out[key][j, m0:m1] = o[key]
            d_j = c_j[a - ea:b - ea] - c[a:b]
            if self.noisy:
                d_j += self.eps[j] * w[a:b]
            dev[j] = d_j
        with np.errstate(invalid="ignore"):
            self.lo[a:b], self.hi[a:b], self.sd[a:b] = _interval_of_deviations(
                dev, c[a:b], self.level)


def _outcome_bounds(out, noise_rep_columns, eps, unc: Uncertainty, k: int) -> dict:
    """lo/hi columns of the bounded outcomes and ``angle_of_peak_sd_deg``, from the draws
    and the noise half-widths of the first-order table."""
    z = unc.z
    rep_columns: dict[str, np.ndarray] = {}
    for key, (val, lo_col, hi_col) in _OUTCOME_COLUMNS.items():
        v = np.asarray(noise_rep_columns[val], dtype=float)
        w_k = (np.asarray(noise_rep_columns[hi_col], dtype=float) - v) / z
        with np.errstate(invalid="ignore"):
            lo_k, hi_k, _ = interval_from_draws(v, out[key], unc.level,
                                                np.where(np.isfinite(w_k), w_k, 0.0), eps)
        rep_columns[lo_col], rep_columns[hi_col] = lo_k, hi_k
    # the draws' spread (parameters) and the noise part of the first-order path, in quadrature
    noise_angle = np.asarray(noise_rep_columns.get("angle_of_peak_sd_deg", np.zeros(k)),
                             dtype=float)
    rep_columns["angle_of_peak_sd_deg"] = (np.hypot(np.std(out["peak_angle_deg"], axis=0),
                                                    np.nan_to_num(noise_angle))
                                           if k else np.zeros(0))
    return rep_columns


def _ratio_bounds(seg, peaks, noise_ratio_rows, eps, unc: Uncertainty) -> list:
    """(lo, hi) of each cw/ccw ratio row: each draw compares its own largest peaks (the
    movement with the largest peak at the stated parameters need not be the largest in
    every draw)."""
    if not noise_ratio_rows:
        return []
    z = unc.z
    per_draw = _draw_ratios(seg, peaks, len(noise_ratio_rows))
    bounds = []
    for q, nr in enumerate(noise_ratio_rows):
        ratio = float(nr["ratio_cw_ccw"])
        rd = per_draw[:, q]
        lo_r, hi_r, _ = interval_from_draws(np.array([ratio]), rd[:, None], unc.level,
                                            np.array([(float(nr["hi"]) - ratio) / z]), eps)
        bounds.append((float(lo_r[0]), float(hi_r[0])))
    return bounds


def _record(model, unc: Uncertainty, nd: int, seed: int) -> dict:
    """The method and its resolution, for the summary and provenance."""
    tail = (1.0 - unc.level) / 2.0 * nd
    return {"method": "Monte Carlo (JCGM 101): scrambled Sobol draws of all uncertain "
                      "parameters and the sensor noise, quantile bounds",
            "draws": nd, "seed": seed,
            "draws_per_tail": tail,
            "resolution": (f"{nd} draws: each {100 * (1 - unc.level) / 2:g} % tail rests on "
                           f"about {tail:.0f} draws; the stated level holds to about "
                           f"±{100 * _content_sd(nd, unc.level):.1f} percentage points "
                           "(one SD, for independent draws)"),
            "nonlinearity_index": nonlinearity_index(model, unc),
            "nonlinearity_threshold": NONLINEAR_THRESHOLD}


def _draw_ratios(seg, peaks: np.ndarray, n_rows: int) -> np.ndarray:
    """cw/ccw ratios of :func:`isocorrect.correct.outcomes.ratios` for every draw, (N, rows).

    Which movements each ratio compares does not depend on the peaks, only the
    largest of them does: the movements of each ratio are found once, by
    letting each movement in turn stand out, then every draw's ratio is its
    largest cw peak over its largest ccw peak (NaN when that is not positive).
    With more movements than draws, ``ratios`` is simply called per draw.
    """
    nd, k = peaks.shape
    if k > nd:
        return np.array([[r["ratio"] for r in _outcomes.ratios(seg, peaks[j])]
                         for j in range(nd)]).reshape(nd, n_rows)
    cw = np.zeros((n_rows, k), bool)
    ccw = np.zeros((n_rows, k), bool)
    for m in range(k):  # per movement: is it among those a ratio compares?
        probe = np.ones(k)
        probe[m] = 2.0
        rows = _outcomes.ratios(seg, probe)
        for q, row in enumerate(rows[:n_rows]):
            cw[q, m] |= row["cw_index"] == m
            ccw[q, m] |= row["ccw_index"] == m
    out = np.full((nd, n_rows), np.nan)
    for q in range(n_rows):
        if cw[q].any() and ccw[q].any():
            num = peaks[:, cw[q]].max(axis=1)
            den = peaks[:, ccw[q]].max(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[:, q] = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
    return out


def _content_sd(n_draws: int, level: float) -> float:
    """SD of the probability held between the two sample quantiles of ``n_draws`` draws.

    For independent draws the content between order statistics r < s is
    Beta(s − r, N − s + r + 1) (Wilks); r, s the (1-based, fractional) ranks
    of the quantiles, 1 + q(N − 1).
    """
    a = (n_draws - 1) * level
    b = n_draws + 1 - a
    return math.sqrt(a * b / ((a + b) ** 2 * (a + b + 1)))


__all__ = ["monte_carlo_bounds", "interval_from_draws", "parameter_draws", "drawn_models",
           "MC_DRAWS", "MC_SEED", "MC_BLOCK_SAMPLES"]
