"""The correction pipeline: a session in, corrected torque with bounds and outcomes out.

:func:`correct_session` runs these stages:

1. the arm's kinematics (α̈ only where an effect needs it) and the reading, checked;
2. the exact inverse of the model, C = ``Model.inverse(kin, R)``, at the stated
   parameters and at each perturbed one, with the sensor noise and its correlation
   length (:mod:`isocorrect.signal.noise`), on threads for long sessions (block by
   block, :mod:`.blocks`, with the perturbed ones after stage 4);
3. the sensitivities and the per-sample variance (:mod:`.uncertainty`), after stage 4;
4. the movements (:func:`isocorrect.segment.segment`) and their outcomes, raw
   and corrected (:mod:`.outcomes`);
5. the per-movement table with bounds (:mod:`.reptable`), from Monte Carlo
   (:mod:`.montecarlo`) when first order is not enough;
6. the per-sample table (made as it is asked for or written), the summary and the
   provenance (:mod:`.result`).

:func:`correct_file` reads a file and corrects it with :class:`.settings.ApplySettings`.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from isocorrect.correct.blocks import BLOCK_ROWS, kinematics_block, map_blocks, pointwise
from isocorrect.correct.gravity import (confirmed_by_passive, gravity_warnings,
                                        limb_table_warnings)
from isocorrect.io.gravity_table import session_table_evidence
from isocorrect.io.heap import release_free_memory
from isocorrect.correct.outcomes import outcomes, peak_at, work_values
from isocorrect.correct.sets import acceleration_times, with_sets
from isocorrect.correct.plausibility import plausibility_warnings
from isocorrect.segment import segment
from isocorrect.correct.reptable import bounded_table, claim_no_bounds
from isocorrect.correct.result import (CorrectionResult, joint_frame, provenance_record,
                                       public_input_name, sample_table, summary_record,
                                       with_file_angles)
from isocorrect.correct.settings import ApplySettings
from isocorrect.correct.untimed import UNTIMED_SMOOTHING, without_time
from isocorrect.correct.variation import set_variation, variation_columns
from isocorrect.correct.uncertainty import (Uncertainty, acceleration_variance,
                                            perturbed_models, propagate)
from isocorrect.errors import InputError
from isocorrect.io.readers import read_session
from isocorrect.io.readers.c3d import map_path
from isocorrect.io.write import file_sha256
from isocorrect.physics.kinematics import Kinematics
from isocorrect.messages import warning
from isocorrect.signal.noise import NoiseModel, noise_min_samples
from isocorrect.signal.rest import session_noise as measured_noise
from isocorrect.units import DEG

#: Moving-average window for the peak of isometric contractions, s.
ISO_PEAK_SMOOTH_S = 0.3

#: File extensions a folder scan picks up by default.
READABLE_EXTENSIONS = (".csv", ".tsv", ".txt", ".ctm", ".parquet", ".pq", ".dat")

#: Extensions a folder scan picks up only when the file's channel map lies beside it (a lab
#: folder's other C3D files are motion-capture trials without dynamometer channels).
MAPPED_EXTENSIONS = (".c3d",)


def readable_by_default(path) -> bool:
    """Whether a folder scan without ``--glob`` picks up ``path``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    bool
        True for :data:`READABLE_EXTENSIONS`, and for a C3D file whose channel map
        (``NAME.c3d.toml`` or ``c3d-map.toml``, docs/c3d.md) lies beside it.
    """
    suffix = Path(path).suffix.lower()
    if suffix in READABLE_EXTENSIONS:
        return True
    return suffix in MAPPED_EXTENSIONS and map_path(Path(path)) is not None


def load_session(path, *, columns: dict[str, str] | None = None, angle_frame: str | None = None,
                 units: dict[str, str] | None = None, fallback_angle_frame: str | None = None):
    """Read one file into a :class:`~isocorrect.io.session.Session`, personal data left out.

    Every file goes through :func:`isocorrect.io.readers.read_session` (isocorrect's
    own tables by its pyarrow reader, ``own_layout=True``). ``fallback_angle_frame`` (a calibration's frame)
    is used only for a plain table that has no frame of its own; vendor exports keep
    their own frames and ``angle_frame`` overrides every file.

    Raises
    ------
    InputError
        Unreadable or unusable file (the message names it).
    """
    path = Path(path)
    if path.is_file() and path.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", path=path)
    fallback = fallback_angle_frame not in (None, "", "model")
    s = read_session(path, columns=columns, angle_frame=angle_frame, units=units,
                     include_personal=False,
                     default_angle_frame=fallback_angle_frame if fallback else None,
                     own_layout=True)
    if not s.sha256:
        s.sha256 = file_sha256(path)
    return s


# -- stage 1: kinematics and reading ----------------------------------------------

def _kinematics(session, model, kin_smooth_s: float | None) -> Kinematics:
    """The arm's kinematics; α̈ (the velocity's derivative) only when an effect needs it."""
    if model.needs_acceleration:
        return session.kinematics(smooth_s=kin_smooth_s)
    return Kinematics(session.alpha_rad, session.alpha_dot_rad_s,
                      np.zeros(len(session)), session.time_s)


def _reading(session) -> np.ndarray:
    """The reading, N·m; InputError when a sample is not finite."""
    r = np.asarray(session.torque_nm, dtype=float)
    if not np.all(np.isfinite(r)):
        i = int(np.flatnonzero(~np.isfinite(r))[0])
        raise InputError(f"torque is not finite at sample {i}", path=session.source)
    return r


# -- stage 2: the model's inverse at the stated and the perturbed parameters --------

@dataclass
class _KeptGeometry:
    """The part of a :class:`~isocorrect.physics.geometry.Geometry` the later stages use."""

    V: np.ndarray
    beta_rad: np.ndarray


@dataclass
class _Evaluated:
    """The inverse at the stated parameters, and what the perturbed models gave."""

    c: np.ndarray
    geom: _KeptGeometry
    grav: np.ndarray
    perturbed: dict = field(default_factory=dict)
    noise_nm: float | None = None
    tau: float = 1.0
    noise_model: NoiseModel | None = None
    pending: list = field(default_factory=list)  # perturbed models not yet evaluated


def _map_threads(fn, args: list[tuple], parallel: bool) -> list:
    """``[fn(*a) for a in args]``, on a few threads when ``parallel``."""
    if not parallel or len(args) < 2:
        return [fn(*a) for a in args]
    with ThreadPoolExecutor(max_workers=min(len(args), os.cpu_count() or 1, 4)) as ex:
        return list(ex.map(lambda a: fn(*a), args))


def _blocks(x: np.ndarray, n_blocks: int, size: int) -> np.ndarray:
    """``n_blocks`` evenly spaced contiguous blocks of ``x`` (for a noise estimate), joined.

    The joins are jumps the estimator's outlier rule leaves out.
    """
    starts = np.linspace(0, x.size - size, n_blocks).astype(int)
    return x[(starts[:, None] + np.arange(size)[None, :]).ravel()]


def _analytic(model, unc: Uncertainty) -> set[str]:
    """The limb parameters whose sensitivity is exact without an evaluation: every
    gravity term ∝ m·l_G, so ∂C/∂m = ΔG/m and ∂C/∂l_G = ΔG/l_G."""
    scales = model.weight_scales_with_mgl
    return {name for name in unc.names
            if scales and name in ("limb_mass_kg", "limb_com_m")
            and float(model.params.get(name, 0.0) or 0.0) > 0}


def session_noise(r, fs, kin, extra=None) -> NoiseModel:
    """The sensor noise of a reading (:func:`isocorrect.signal.rest.session_noise`): the
    measurement noise of the recording, from its high-frequency residual, or from its
    stretches at rest where the movements' smooth cannot see it; never from the differences
    between repetitions (the subject's variation: :mod:`isocorrect.correct.variation`).

    Parameters
    ----------
    r : ndarray
        Reading, N·m.
    fs : float
        Sampling rate, Hz.
    kin : Kinematics
    extra : dict, optional
        The session's labels (unused; kept for callers).

    Returns
    -------
    NoiseModel
    """
    v = np.abs(kin.alpha_dot_rad_s) / DEG
    return measured_noise(r, fs, v)


def _evaluate(model, unc: Uncertainty, pert, analytic, kin, r, fs, extra=None) -> _Evaluated:
    """Every independent array program of stage 2, on threads for long sessions."""
    n = r.size
    # the noise of a long session from 50 evenly spaced blocks of 2000 samples: its
    # cost stays bounded
    big = n > 100_000
    r_noise = _blocks(r, 50, 2000) if big else r
    v_noise = np.abs(kin.alpha_dot_rad_s) / DEG  # only slow stretches, or shorter windows
    v_noise = _blocks(v_noise, 50, 2000) if big else v_noise

    def evaluate(what, m_i, name):
        if what == "noise":  # its SD and correlation length (work and power bounds)
            if big:
                return measured_noise(r_noise, fs, v_noise)
            return session_noise(r, fs, kin, extra)
        if what == "geometry":  # only V and β are used again: the rest is freed at once
            g = m_i.geometry(kin.alpha_rad)
            return _KeptGeometry(g.V, g.beta_rad)
        if what == "beta":
            return m_i.inverse_and_limb_angle(kin, r)
        return m_i.inverse(kin, r)

    weight = model.has_weight
    moves_beta = model.limb_angle_parameters
    jobs = [("inverse", model, ""), ("geometry", model, "")]
    if weight:
        jobs.append(("inverse", model.without_weight(), ""))
    for (m_i, h), name in zip(pert, unc.names):
        if name not in analytic:
            jobs.append(("beta" if name in moves_beta else "inverse", m_i, name))
    side = [("noise", None, "")]
    first, later = (3 if weight else 2), []
    if n > BLOCK_ROWS and all(pointwise(j[1]) for j in jobs):  # a block's temporaries
        jobs, later = jobs[:first], jobs[first:]  # the perturbed models' after segmenting
        out = _evaluate_blocks(jobs, kin, r, lambda: evaluate(*side[0]))
    else:
        out = _map_threads(evaluate, jobs + side, parallel=n >= 100_000)
    side_out = dict(zip([j[0] for j in side], out[len(jobs):]))
    c = out[0]
    nm = side_out["noise"]
    return _Evaluated(c=c, geom=out[1], grav=c - out[2] if weight else np.zeros(n),
                      perturbed=dict(zip([j[2] for j in jobs[first:]], out[first:len(jobs)])),
                      noise_nm=nm.sd_nm, tau=nm.tau_samples, noise_model=nm, pending=later)


def _evaluate_pending(ev: _Evaluated, kin, r) -> None:
    """The perturbed models' curves :func:`_evaluate` left for later, into ``ev.perturbed``."""
    if ev.pending:
        out = _evaluate_blocks(ev.pending, kin, r, None)
        ev.perturbed = dict(zip([j[2] for j in ev.pending], out))
        ev.pending = []


def _evaluate_blocks(jobs, kin, r, side) -> list:
    """The model jobs of :func:`_evaluate` block by block (:mod:`.blocks`), then ``side()``:
    the same outputs, each one whole array (or the pair of them)."""
    widths = [1 if what == "inverse" else 2 for what, _, _ in jobs]

    def block(lo: int, hi: int) -> list:
        kb, rb = kinematics_block(kin, lo, hi), r[lo:hi]
        res = []
        for what, m_i, _ in jobs:
            if what == "geometry":
                g = m_i.geometry(kb.alpha_rad)
                res.append((g.V, g.beta_rad))
            else:
                res.append(m_i.inverse_and_limb_angle(kb, rb) if what == "beta"
                           else (m_i.inverse(kb, rb),))
        return res

    groups, side_out = map_blocks(block, r.size, widths, side)
    out = [g[0] if what == "inverse" else _KeptGeometry(*g) if what == "geometry" else g
           for g, (what, _, _) in zip(groups, jobs)]
    return out + [side_out]


#: The warning for a session in which the segmentation finds nothing to report.
NO_REPETITION = warning("correct.no_repetition", "no repetition found (no movement or "
                        "contraction above the thresholds)", value=0)


# -- stage 3: noise, sensitivities, per-sample variance ------------------------------

def _noise(unc: Uncertainty, estimated, n: int, fs: float, warnings: list[str]):
    """(noise SD, whether it is known, where it came from); a warning when unknown."""
    if unc.noise_nm is not None:
        return float(unc.noise_nm), True, "given"
    if math.isfinite(estimated.sd_nm):
        if estimated.lower_bound:
            warnings.append(warning("correct.noise_lower_bound",
                                    f"sensor noise: {estimated.note}; the error bounds are "
                                    "lower bounds too (they may be too narrow; the variation "
                                    "between repetitions is not added to them): give "
                                    "`noise_nm`, the device's noise, if it is known",
                                    value=estimated.sd_nm))
        return estimated.sd_nm, True, f"estimated from the data: {estimated.note}"
    # too short for the smoother: say so, claim nothing
    need = noise_min_samples(fs)
    why = (f"{n} samples are too few to estimate it, {need} are needed at {fs:g} Hz"
           if need else "no regular sampling rate to estimate it from")
    warnings.append(warning("correct.noise_not_estimated",
                            f"sensor noise not estimated: {why}; the error bounds leave it out"
                            + (" (parameters only)" if unc.names else " (no bounds given)")
                            + ": give `noise_nm` to include it", value=n))
    return 0.0, False, f"{why}; give `noise_nm`"


def _reading_gain(model, kin, r, ev: _Evaluated) -> np.ndarray:
    """∂C/∂R per sample: 1/V when the inverse is linear in R, else numerically."""
    if not model.inverse_gain_varies:
        return 1.0 / ev.geom.V  # C = (R + G_erg + S ds/dα) / V + limb terms
    delta = 1e-3
    if r.size > BLOCK_ROWS and pointwise(model):  # a block's temporaries, not the whole's
        def block(lo, hi):
            c_b = model.inverse(kinematics_block(kin, lo, hi), r[lo:hi] + delta)
            return [((c_b - ev.c[lo:hi]) / delta,)]
        return map_blocks(block, r.size, [1])[0][0][0]
    return (model.inverse(kin, r + delta) - ev.c) / delta


def _perturbed_curves(model, unc: Uncertainty, pert, analytic, ev: _Evaluated):
    """Each perturbed model's corrected torque (or a function making it: C + h·ΔG/θ for a
    limb parameter) and limb angle."""
    beta = ev.geom.beta_rad
    pert_c, pert_beta = [], []
    for (m_i, h), name in zip(pert, unc.names):
        if name in analytic:  # made when its outcomes are, one at a time
            m = float(model.params[name])
            pert_c.append(lambda h=h, m=m: ev.c + h * (ev.grav / m))
            pert_beta.append(beta)
            continue
        res_i = ev.perturbed[name]
        c_i, b_i = res_i if name in model.limb_angle_parameters else (res_i, beta)
        pert_c.append(c_i)
        pert_beta.append(b_i)
    return pert_c, pert_beta


def _sensitivities(model, unc: Uncertainty, pert, analytic, ev: _Evaluated, pert_c,
                   lo: int, hi: int) -> list:
    """∂C/∂θ_i at samples ``lo:hi``."""
    c = ev.c[lo:hi]
    return [ev.grav[lo:hi] / float(model.params[name]) if name in analytic
            else (c_i[lo:hi] - c) / h
            for (_, h), name, c_i in zip(pert, unc.names, pert_c)]


def _variance(model, unc: Uncertainty, pert, analytic, kin, r, ev: _Evaluated):
    """∂C/∂R and the perturbed curves (corrected torque, limb angle); ``ev.perturbed``
    is emptied: each array lives only as long as a later stage needs it."""
    gain = _reading_gain(model, kin, r, ev)
    pert_c, pert_beta = _perturbed_curves(model, unc, pert, analytic, ev)
    ev.perturbed = {}
    return gain, pert_c, pert_beta


def _sample_sd(model, unc: Uncertainty, pert, analytic, ev: _Evaluated, pert_c, gain,
               noise) -> np.ndarray:
    """The per-sample SD of the corrected torque, N·m; the sensitivities exist a block of
    samples at a time."""
    n, acc = ev.c.size, noise.accel_var
    sd = np.empty(n)
    for lo in range(0, n, BLOCK_ROWS):
        hi = min(lo + BLOCK_ROWS, n)
        derivs = _sensitivities(model, unc, pert, analytic, ev, pert_c, lo, hi)
        acc_b = acc[lo:hi] if isinstance(acc, np.ndarray) else acc
        sd[lo:hi] = np.sqrt(propagate(derivs, unc.cov) + (gain[lo:hi] * noise.sd_nm) ** 2
                            + acc_b)
    return sd


# -- stage 4: movements and their outcomes ------------------------------------------

def _smoothing(peak_smooth_s: float, fs: float, timed: bool = True) -> dict:
    """The peak smooths, samples: ``smooth_n`` (Savitzky–Golay) and ``smooth_n_iso``."""
    if not timed:
        return dict(UNTIMED_SMOOTHING)
    smooth_n = max(1, int(round(peak_smooth_s * fs)) | 1) if math.isfinite(fs) else 1
    iso_n = max(1, int(round(ISO_PEAK_SMOOTH_S * fs)) | 1) if math.isfinite(fs) else 1
    return dict(smooth_n=smooth_n, smooth_n_iso=iso_n)


def _perturbed_outcomes(seg, cor_o, pert_c, pert_beta, t, sm) -> list[dict]:
    """Each perturbed model's outcomes, at the base peak sample (envelope theorem)."""
    pidx = cor_o["peak_index"]
    dur = cor_o["duration_s"]
    out = []
    for c_i, b_i in zip(pert_c, pert_beta):
        c_i = c_i() if callable(c_i) else c_i
        w_i, _ = work_values(seg, b_i, c_i, t)
        with np.errstate(invalid="ignore", divide="ignore"):
            p_i = np.where(dur > 0, w_i / np.where(dur > 0, dur, 1.0), np.nan)
        out.append({"peak_nm": peak_at(seg, c_i, pidx, **sm),
                    "peak_angle_deg": b_i[pidx] / DEG, "work_j": w_i, "power_w": p_i})
    return out


def _movements(session, kin, r, t, ev: _Evaluated, noise, sm, warnings):
    """Stage 4: the segmentation and the outcomes, raw and corrected (before the
    variance of stage 3 exists: the segmentation's temporaries do not meet it)."""
    seg = segment(t, kin.alpha_dot_rad_s, ev.c, session.extra, noise_nm=noise.sd_nm,
                  metadata=session.metadata, raw_torque_nm=r)
    release_free_memory(r.size)
    warnings.extend(seg.warnings)
    evidence = session_table_evidence(session, seg)  # the file's gravity table, checked
    if evidence is not None:
        warnings.extend(evidence.warnings())
        seg.notes.extend(confirmed_by_passive(warnings, evidence))
    raw_o = outcomes(seg, kin.alpha_rad, r, t, **sm)
    cor_o = outcomes(seg, ev.geom.beta_rad, ev.c, t, **sm)
    # the arm's speed is the same raw and corrected: one column
    target = (seg.programmed_speed_dps if seg.programmed_speed_dps is not None
              else np.zeros(seg.n_movements))
    acc = acceleration_times(t, kin.alpha_dot_rad_s / DEG, seg.starts, seg.stops, target)
    cor_o["acceleration_time_s"] = np.where(np.asarray(seg.kind) == "dynamic", acc, np.nan)
    return seg, raw_o, cor_o


# -- stage 5: the per-movement table with bounds -------------------------------------

def _bounds(model, unc: Uncertainty, pert, analytic, kin, r, t, ev: _Evaluated, seg, raw_o,
            cor_o, noise, sm):
    """Stages 3 and 5: the perturbed curves and their outcomes, the per-sample SD, the
    per-movement table with bounds; each array freed once nothing later needs it.

    Returns
    -------
    (Table, ndarray)
        The per-movement table and the per-sample SD, N·m.
    """
    _evaluate_pending(ev, kin, r)
    gain, pert_c, pert_beta = _variance(model, unc, pert, analytic, kin, r, ev)
    pert_o = _perturbed_outcomes(seg, cor_o, pert_c, pert_beta, t, sm)
    sd = _sample_sd(model, unc, pert, analytic, ev, pert_c, gain, noise)
    del pert_c, pert_beta
    release_free_memory(r.size)
    table = bounded_table(model, unc, kin, r, t, seg, ev.c, ev.geom.beta_rad, gain,
                          noise.sd_nm, noise.tau, raw_o, cor_o, pert_o,
                          [h for _, h in pert], sm, noise.accel_var)
    if table.mc is not None:
        sd = table.mc["sd"]
    if not noise.known and not unc.names:  # nothing the bounds could cover: none claimed
        sd = np.full(r.size, np.nan)
        claim_no_bounds(table, seg.n_movements)
    # when and how fast the arm moved at the raw peak (the reading's own peak sample)
    raw_peak = np.asarray(raw_o["peak_index"], dtype=np.int64)
    table.columns["time_of_peak_raw_s"] = t[raw_peak]
    table.columns["velocity_at_peak_raw_dps"] = kin.alpha_dot_rad_s[raw_peak] / DEG
    # how much the repetitions differ: an outcome of its own, never in the bounds
    table.variation = set_variation(table.columns)
    table.columns |= variation_columns(table.columns, table.variation)
    return table, sd


# -- stage 6: tables, summary, provenance --------------------------------------------

@dataclass
class _Noise:
    """The sensor noise of a session as the summary reports it."""

    sd_nm: float
    known: bool
    source: str
    tau: float
    accel_var: object = 0.0  # Var C per sample from the noise of α̈, N·m²


def correct_session(session, model, uncertainty: Uncertainty | None = None, *,
                    peak_smooth_s: float = 0.1, kin_smooth_s: float | None = None,
                    notes: list[str] | None = None, warnings: list[str] | None = None,
                    include_personal: bool = False, release_inputs: bool = False,
                    body_mass_kg: float | None = None) -> CorrectionResult:
    """Correct one session, with error bounds and per-movement outcomes.

    Parameters
    ----------
    session : Session
        Samples in SI, model frame (from a reader).
    model : Model
        The physics to invert, including the ergometer's gravity model.
    uncertainty : Uncertainty, optional
        SDs/covariance of the parameters and the noise SD (None: parameters
        exact, noise estimated from the data).
    peak_smooth_s : float
        Longest Savitzky–Golay (cubic) window for peak torque, s (and at most 3°).
    kin_smooth_s : float, optional
        Window of the derivative giving α̈, s (None: chosen from the sampling rate).
    notes, warnings : list of str, optional
        Notes (where the settings came from) and warnings (an assumed gravity model) to
        keep in the summary with the session's own.
    include_personal : bool
        Keep a Cybex file name's subject prefix in the summary and provenance.
    release_inputs : bool
        Empty ``session.extra`` (the file's labels) once the segmentation has used them:
        for a caller that drops the session afterwards (less memory on long sessions).
    body_mass_kg : float, optional
        Peak torque per body mass, per movement and per set (``summary["sets"]``).

    Returns
    -------
    CorrectionResult

    Raises
    ------
    ParameterError
        Parameters out of range, an uncertainty for a parameter not in the model.
    InputError
        Fewer than two samples, or a reading that is not finite.
    """
    unc = uncertainty or Uncertainty()
    n = len(session)
    if n < 2:
        raise InputError(f"only {n} sample(s): nothing to correct", path=session.source)
    kin = _kinematics(session, model, kin_smooth_s)
    r = _reading(session)
    t = np.asarray(session.time_s, dtype=float)
    fs = session.sampling_rate_hz if session.time_known else 1.0  # no time: per sample
    pert, analytic = perturbed_models(model, unc), _analytic(model, unc)
    ev = _evaluate(model, unc, pert, analytic, kin, r, fs, session.extra)
    if not session.time_known:
        ev.noise_model = ev.noise_model.without_time()
    release_free_memory(n)  # each stage's holes handed back before the next one
    warnings = [*session.warnings, *(warnings or []), *gravity_warnings(session, model)]
    sd_n, known, source = _noise(unc, ev.noise_model, n, fs, warnings)
    noise = _Noise(sd_n, known, source, ev.tau if sd_n > 0 else 1.0,
                   acceleration_variance(model, kin, r, ev.c))
    sm = _smoothing(peak_smooth_s, fs, session.time_known)
    seg, raw_o, cor_o = _movements(session, kin, r, t, ev, noise, sm, warnings)
    if release_inputs:  # the file's labels served the segmentation: nothing later reads them
        session.extra = {}
    release_free_memory(n)
    table, sd = _bounds(model, unc, pert, analytic, kin, r, t, ev, seg, raw_o, cor_o, noise,
                        sm)
    del cor_o
    if not session.time_known:  # what is in seconds is left empty
        notes = [*(notes or []), *without_time(table.columns, {})]
        t = np.full(n, np.nan)
    cols = sample_table(session, kin, t, r, ev, sd, unc.z, seg, table.mc)
    name = public_input_name(session, include_personal)
    warnings.extend([NO_REPETITION] if seg.n_movements == 0 else [])
    summary = summary_record(session, model, unc, name, ev, sd, seg, noise, table, notes,
                             warnings)
    summary |= {"sets": with_sets(table.columns, body_mass_kg), "variation": table.variation}
    return CorrectionResult(columns=cols,
                            rep_columns=with_file_angles(table.columns, joint_frame(session)),
                            summary=summary,
                            provenance=provenance_record(session, model, name, summary),
                            model=model)


def _drop_unused(session) -> None:
    """Let go of the columns a correction does not use (a simulated table's truth)."""
    session.reference_torque_nm = None
    session.limb_angle_rad = None
    session.extra.pop("torque_level_nm", None)


def correct_file(path, settings: ApplySettings) -> CorrectionResult:
    """Read ``path`` and correct it with ``settings``.

    Raises
    ------
    InputError, ParameterError
        With one line naming the file.
    """
    session = load_session(path, columns=settings.columns, angle_frame=settings.angle_frame,
                           units=settings.units,
                           fallback_angle_frame=settings.calibration_angle_frame)
    _drop_unused(session)
    model = settings.model_for(session)
    _, g_notes, g_warns = settings.gravity_for(session)
    g_warns = (plausibility_warnings(model, settings.params, settings.sources) + g_warns
               + limb_table_warnings(settings.limb_from_table, model))
    res = correct_session(session, model, settings.uncertainty(model),
                          peak_smooth_s=settings.peak_smooth_s,
                          notes=list(settings.notes) + g_notes, warnings=g_warns,
                          include_personal=settings.include_personal, release_inputs=True,
                          body_mass_kg=settings.body_mass_kg)
    # what made these outputs, so that a batch can tell whether they are still current
    if settings.session_key is not None:  # the key given replaces the file's own
        res.provenance["session"] = res.provenance["session"] | {"key": settings.session_key}
    res.provenance["settings"] = settings.fingerprint()
    res.provenance["settings_sha256"] = settings.fingerprint_sha256()
    if settings.calibration_sha256:
        res.provenance["calibration_sha256"] = settings.calibration_sha256
    release_free_memory(len(session))  # the correction's arrays, before the writing
    return res


__all__ = ["correct_session", "correct_file", "load_session", "READABLE_EXTENSIONS",
           "MAPPED_EXTENSIONS", "readable_by_default",
           "ISO_PEAK_SMOOTH_S"]
