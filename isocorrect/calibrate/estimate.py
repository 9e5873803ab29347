"""``estimate_offset``: E and φ (and m·g·l_G) from calibration runs, with checks.

Pipeline: pool the runs (one file per isometric angle is fine) → pick the
samples the method can use → linear start → the model's fit from several
starts (:mod:`isocorrect.calibrate.problems`, on :class:`~isocorrect.physics.model.Model`
and :mod:`isocorrect.fit`) → covariance that allows for correlated residuals
(:mod:`isocorrect.fit.covariance`) → identifiability checks
(:mod:`isocorrect.calibrate.identify`).

Noise floor (reported next to the residual RMS): the project's noise model
(:func:`isocorrect.signal.noise.estimate_noise`) on each run's fit residual, a
local quadratic (Savitzky–Golay, 0.2 s) removed and the part of a low-passed noise
the smooth takes put back, pooled over runs (before the fit, the same on the
observations sets the robust losses' scale). It removes anything smooth (signal,
slow model misfit) and keeps the sensor noise, white or filtered. The residual's
shape (sensor effects): :mod:`isocorrect.calibrate.checks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from isocorrect.calibrate import problems as M
from isocorrect.calibrate.checks import (  # noqa: F401 (re-exported)
    EXAMPLE_LIMB, GRAVITY_WORDS, check_gravity_options, gravity_hint, gravity_record,
    mgl_checks, resolve_gravity, shape_checks, unmodelled_gravity)
from isocorrect.calibrate.identify import check, plausibility_warnings
from isocorrect.calibrate.schema import Calibration, OffsetNumbers
from isocorrect.errors import FitError, InputError, UsageError
from isocorrect.fit.covariance import Z95, block_bootstrap_covariance, ess_covariance
from isocorrect.messages import Message, note, warning
from isocorrect.segment import motion_direction
from isocorrect.signal.derivative import derivative
from isocorrect.signal.noise import estimate_noise
from isocorrect.units import G

METHOD_NAMES = ("reference", "limb-angle", "gravity")
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
#: Gravity method: samples with |α̈| above this are dropped (limb inertia in the ramps), rad/s².
GRAVITY_MAX_ACCEL = 0.5
#: Gravity method: only slow samples are used (a passive sweep), rad/s (60 °/s). Faster
#: movements in the same file (e.g. an eccentric set after a CPM sweep) are likely active.
GRAVITY_MAX_SPEED = math.radians(60.0)


@dataclass
class Pooled:
    """Samples of all runs, concatenated, with the run index of each."""

    alpha_rad: np.ndarray
    time_s: np.ndarray
    reading_nm: np.ndarray
    reference_nm: np.ndarray | None
    beta_rad: np.ndarray | None
    alpha_dot: np.ndarray
    alpha_ddot: np.ndarray
    run: np.ndarray
    names: list[str]


def _source_name(s, k: int) -> str:
    return str(s.source) if s.source is not None else f"run {k + 1}"


def pool(sessions: Sequence, need: str | None = None) -> Pooled:
    """Concatenate sessions; ``need`` = ``reference``/``limb`` requires that channel in each."""
    if not sessions:
        raise UsageError("no calibration runs given")
    names = [_source_name(s, k) for k, s in enumerate(sessions)]
    for s, nm in zip(sessions, names):
        if need == "reference" and s.reference_torque_nm is None:
            raise InputError("no reference torque column (reference_torque_nm): the reference "
                             "method needs the known joint torque; use `method` limb-angle or "
                             "gravity, or map the column with `columns` reference_torque=NAME",
                             path=nm)
        if need == "limb" and s.limb_angle_rad is None:
            raise InputError("no limb-angle column (limb_angle_deg): the limb-angle method needs "
                             "the measured limb angle β", path=nm)
    acc = []
    for s in sessions:
        try:
            acc.append(s.kinematics().alpha_ddot_rad_s2)
        except Exception:
            acc.append(np.zeros(len(s)))
    cat = np.concatenate
    return Pooled(
        alpha_rad=cat([s.alpha_rad for s in sessions]),
        time_s=cat([s.time_s for s in sessions]),
        reading_nm=cat([s.torque_nm for s in sessions]),
        reference_nm=(cat([s.reference_torque_nm for s in sessions])
                      if all(s.reference_torque_nm is not None for s in sessions) else None),
        beta_rad=(cat([s.limb_angle_rad for s in sessions])
                  if all(s.limb_angle_rad is not None for s in sessions) else None),
        alpha_dot=cat([s.alpha_dot_rad_s for s in sessions]),
        alpha_ddot=cat(acc),
        run=cat([np.full(len(s), k) for k, s in enumerate(sessions)]),
        names=names)


def default_min_reference(reference_nm: np.ndarray) -> float:
    """|C_ref| threshold: 10 % of the 99th percentile of |C_ref|, at least 1 N·m."""
    ref = np.abs(reference_nm[np.isfinite(reference_nm)])
    if ref.size == 0:
        return 1.0
    return max(1.0, 0.1 * float(np.percentile(ref, 99)))


def method_note(method: str, why: str) -> Message:
    """The note saying which method ``method="auto"`` chose (:func:`choose_method`) and why."""
    return note("calibrate.method_chosen", f"method: {method} (auto: {why})", value=method)


def choose_method(sessions: Sequence) -> tuple[str, str]:
    """``auto``: reference > limb-angle > gravity, from the channels present.

    Returns
    -------
    method, reason
    """
    refs = [s.reference_torque_nm for s in sessions]
    if all(r is not None for r in refs):
        big = [np.nanmax(np.abs(r)) if r.size else 0.0 for r in refs]
        if all(b >= 1.0 for b in big):
            return "reference", "every run has a reference torque column"
    if all(s.limb_angle_rad is not None for s in sessions):
        return "limb-angle", "the runs have a limb-angle channel and no usable reference torque"
    return "gravity", ("no reference torque and no limb-angle channel: fitting the passive "
                       "gravity signature (the ergometer's gravity correction must be off)")


def noise_floor(values: np.ndarray, time_s: np.ndarray, run: np.ndarray) -> float:
    """The sensor noise of ``values`` per run (:func:`isocorrect.signal.noise.estimate_noise`,
    a 0.2 s quadratic smooth), pooled by sample count (module docstring)."""
    num, den = 0.0, 0
    for k in np.unique(run):
        sel = run == k
        v = values[sel]
        t = time_s[sel]
        if v.size < 9:
            continue
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.01
        sd = estimate_noise(v, 1.0 / dt if dt > 0 else 100.0, window_s=0.2, order=2).sd_nm
        if not sd > 0:
            continue
        num += sd * sd * v.size
        den += v.size
    return float(math.sqrt(num / den)) if den else float("nan")


@dataclass
class OffsetEstimate(OffsetNumbers):
    """The result of :func:`estimate_offset`.

    ``cov`` is the covariance of (E, phi_deg); intervals are 95 %. For the
    limb-angle method residuals and the noise floor are in degrees, otherwise N·m.
    """

    method: str
    E: float
    phi_deg: float
    cov: np.ndarray
    arm_length_m: float
    E_interval: tuple[float, float]
    phi_interval_deg: tuple[float, float]
    n_samples: int
    n_eff: float
    residual_rms: float
    noise_floor: float
    residual_unit: str
    loss: str
    uncertainty: str
    alpha_used_rad: np.ndarray
    residual: np.ndarray
    observed: np.ndarray
    fitted: np.ndarray
    run_used: np.ndarray
    correlation: float
    starts: int
    start_costs: list[float]
    mgl_nm: float | None = None
    mgl_interval_nm: tuple[float, float] | None = None
    full_cov: np.ndarray | None = None
    names: list[str] = field(default_factory=list)
    problems: list[Message] = field(default_factory=list)
    warnings: list[Message] = field(default_factory=list)
    notes: list[Message] = field(default_factory=list)
    block_lengths: list[int] | None = None
    min_reference_nm: float | None = None
    frame: dict[str, Any] = field(default_factory=dict)
    sources: list[str] = field(default_factory=list)
    #: How the limb's weight entered the fit (reference method): ``modelled``, ``model``
    #: (the ergometer's gravity model), ``limb_mass_kg``, ``limb_com_m``, ``mgl_nm``,
    #: ``fitted`` (m·g·l_G free), ``weigh_angle_deg``; or, when not modelled, the size
    #: of what an example limb would leave (``example_*``).
    gravity: dict[str, Any] = field(default_factory=dict)
    #: Sensor effects looked for in the residual's shape (:func:`~isocorrect.calibrate.checks.shape_checks`).
    shape: dict[str, Any] = field(default_factory=dict)

    @property
    def identifiable(self) -> bool:
        return not self.problems

    @property
    def d_interval_cm(self) -> tuple[float, float]:
        return (self.E_interval[0] * self.arm_length_m * 100,
                self.E_interval[1] * self.arm_length_m * 100)

    def anatomy(self) -> dict[str, float]:
        """Joint centre relative to the axis for the knee set-up: +x anterior, +y superior, cm."""
        d = self.d_cm
        return {"anterior_cm": d * math.cos(math.radians(self.phi_deg)),
                "superior_cm": d * math.sin(math.radians(self.phi_deg))}

    def anatomy_words(self) -> str:
        an = self.anatomy()
        a, s = an["anterior_cm"], an["superior_cm"]
        return (f"joint centre {abs(a):.1f} cm {'anterior' if a >= 0 else 'posterior'}, "
                f"{abs(s):.1f} cm {'superior' if s >= 0 else 'inferior'} of the axis")

    def to_dict(self) -> dict[str, Any]:
        """The ``--json`` record."""
        d_lo, d_hi = self.d_interval_cm
        out: dict[str, Any] = {
            "method": self.method,
            "E": self.E, "E_lo": self.E_interval[0], "E_hi": self.E_interval[1],
            "E_se": self.E_stderr,
            "phi_deg": self.phi_deg, "phi_lo_deg": self.phi_interval_deg[0],
            "phi_hi_deg": self.phi_interval_deg[1], "phi_se_deg": self.phi_stderr_deg,
            "d_cm": self.d_cm, "d_lo_cm": d_lo, "d_hi_cm": d_hi,
            "arm_length_m": self.arm_length_m,
            "cov": self.cov.tolist(), "correlation_E_phi": self.correlation,
            "residual_rms": self.residual_rms, "noise_floor": self.noise_floor,
            "residual_unit": self.residual_unit,
            "n_samples": self.n_samples, "n_eff": self.n_eff,
            "loss": self.loss, "uncertainty": self.uncertainty,
            "interval_level": 0.95,
            "identifiable": self.identifiable, "problems": list(self.problems),
            "warnings": list(self.warnings), "notes": list(self.notes),
            "anatomy_knee": self.anatomy(), "frame": dict(self.frame),
        }
        if self.residual_unit == "N·m":
            out["residual_rms_nm"] = self.residual_rms
            out["noise_floor_nm"] = self.noise_floor
        else:
            out["residual_rms_deg"] = self.residual_rms
            out["noise_floor_deg"] = self.noise_floor
            out["residual_rms_nm"] = None
        if self.mgl_nm is not None:
            out["mgl_nm"] = self.mgl_nm
            out["mgl_lo_nm"], out["mgl_hi_nm"] = self.mgl_interval_nm
        if self.gravity:
            out["gravity"] = dict(self.gravity)
        if self.shape:
            out["sensor_effects"] = {k: dict(v) for k, v in self.shape.items()}
        if self.block_lengths is not None:
            out["block_lengths"] = list(self.block_lengths)
        return out

    def to_calibration(self, provenance: dict[str, Any] | None = None):
        """The :class:`~isocorrect.calibrate.schema.Calibration` to write."""
        fit = {"residual_rms": self.residual_rms, "noise_floor": self.noise_floor,
               "residual_unit": self.residual_unit, "n_samples": self.n_samples,
               "n_eff": self.n_eff, "loss": self.loss, "starts": self.starts,
               "correlation_E_phi": self.correlation, "runs": len(self.sources)}
        if self.residual_unit == "N·m":
            fit["residual_rms_nm"] = self.residual_rms
            fit["noise_floor_nm"] = self.noise_floor
        if self.min_reference_nm is not None:
            fit["min_reference_nm"] = self.min_reference_nm
        grav = None
        if self.gravity.get("modelled"):
            grav = {k: v for k, v in self.gravity.items() if v is not None}
        if self.mgl_nm is not None:
            grav = {**(grav or {}), "mgl_nm": self.mgl_nm,
                    "mgl_interval_nm": list(self.mgl_interval_nm)}
        frame = dict(self.frame) or {"name": "model", "sign": 1.0, "zero_deg": 0.0}
        return Calibration(
            E=self.E, phi_deg=self.phi_deg, cov=self.cov, arm_length_m=self.arm_length_m,
            angle_frame=str(frame.get("name", "model")), method=self.method, frame=frame,
            interval={"level": 0.95, "method": self.uncertainty, "E": list(self.E_interval),
                      "phi_deg": list(self.phi_interval_deg), "d_cm": list(self.d_interval_cm)},
            fit=fit, gravity=grav,
            anatomy={**self.anatomy(), "convention": "knee set-up: +x anterior (the direction "
                     "the extended shank points), +y superior"},
            identifiable=self.identifiable, warnings=[*self.problems, *self.warnings],
            provenance=provenance or {})

    def residual_table(self, n_bins: int = 8) -> list[dict[str, float]]:
        """Residual binned by arm angle: lo_deg, hi_deg, n, mean, rms (residual unit)."""
        a = np.rad2deg(self.alpha_used_rad)
        r = self.residual
        lo, hi = float(a.min()), float(a.max())
        if hi - lo < 1e-9:
            edges = np.array([lo - 0.5, hi + 0.5])
        else:
            edges = np.linspace(lo, hi, n_bins + 1)
        k = np.clip(np.searchsorted(edges, a, side="right") - 1, 0, edges.size - 2)
        rows = []
        for j in range(edges.size - 1):
            sel = k == j
            if not np.any(sel):
                continue
            rows.append({"lo_deg": float(edges[j]), "hi_deg": float(edges[j + 1]),
                         "n": int(sel.sum()), "mean": float(r[sel].mean()),
                         "rms": float(np.sqrt(np.mean(r[sel] ** 2)))})
        return rows


def estimate_offset(sessions: Sequence, *, method: str = "auto", arm_length_m: float = 0.4,
                    loss: str = "linear", f_scale: float | None = None,
                    min_reference_nm: float | None = None, uncertainty: str = "ess",
                    n_boot: int = 200, seed: int = 0, fit_zero: bool = False,
                    n_phi_starts: int = 8, max_nfev: int | None = None,
                    limb_mass_kg: float | None = None, limb_com_m: float | None = None,
                    gravity_model: str | None = None, weigh_angle_deg: float | None = None,
                    fit_mgl: bool = False) -> OffsetEstimate:
    """Estimate E and φ (and m·g·l_G for ``gravity``) from one or more runs.

    Parameters
    ----------
    sessions : sequence of :class:`~isocorrect.io.session.Session`
        Calibration runs, model frame; pooled into one fit.
    method : {"auto", "reference", "limb-angle", "gravity"}
    arm_length_m, loss, f_scale, min_reference_nm, uncertainty, n_boot, seed
        l_e (m, d = E·l_e); ``linear``/``soft_l1``/``huber``/``cauchy`` with the scale
        (default 3 × the noise floor); |C_ref| threshold (:func:`default_min_reference`);
        ``ess`` or ``bootstrap`` (moving blocks) with its replicates and seed.
    fit_zero, n_phi_starts, max_nfev
        Limb-angle: fit the β channel's zero; extra φ starts; evaluations per start.
    limb_mass_kg, limb_com_m, gravity_model, weigh_angle_deg, fit_mgl
        Reference method: the limb on the pad (kg, m) held in the forward model
        offset+gravity; the ergometer's gravity model (``none``/``perfect``/``weigh``,
        :func:`~isocorrect.calibrate.checks.resolve_gravity`); ``fit_mgl`` fits m·g·l_G.
        Without a limb, the estimate says how far :data:`EXAMPLE_LIMB` would move E and φ.

    Returns
    -------
    OffsetEstimate
        ``problems`` non-empty: E and φ not identifiable (the CLI writes no file). The
        residual's shape: :func:`~isocorrect.calibrate.checks.shape_checks`.

    Raises
    ------
    InputError
        Missing channel, constant angle, too few usable samples.
    FitError
        No convergence, or the bound E → 1.
    UsageError
        Unknown option; a limb mass without its centre of mass; a gravity model the method
        cannot use.
    """
    _check_options(method, loss, uncertainty, arm_length_m)
    notes: list[Message] = []
    warnings: list[Message] = plausibility_warnings(arm_length_m, limb_mass_kg, limb_com_m)
    if method == "auto":
        method, why = choose_method(sessions)
        notes.append(method_note(method, why))
    grav_model, grav_note = resolve_gravity(sessions, method, gravity_model, weigh_angle_deg,
                                            limb_mass_kg, limb_com_m, fit_mgl)
    if grav_note:
        notes.append(grav_note)
    data = pool(sessions, {"reference": "reference", "limb-angle": "limb"}.get(method))
    where = data.names[0] if len(data.names) == 1 else f"{len(data.names)} runs"
    ok, thr = _usable(data, sessions, method, min_reference_nm, where, notes, warnings)
    a, run = data.alpha_rad[ok], data.run[ok]
    gterm = _gravity_term(method, grav_model, limb_mass_kg, limb_com_m, weigh_angle_deg, fit_mgl)
    prob, obs_for_floor = _problem(data, ok, method, fit_zero, gterm, where)
    scale = 1.0 if method != "limb-angle" else 180 / math.pi
    floor = noise_floor(obs_for_floor, data.time_s[ok], run) * scale
    fs = f_scale if f_scale is not None else (3 * floor / scale if floor > 0 else 1.0)
    starts = prob.starts(n_phi_starts)
    x = (sol := _solve(prob, starts, loss, fs, max_nfev, where)).x
    floor = noise_floor(prob.residual(x), data.time_s[ok], run) * scale  # (module docstring)
    cov_full, n_eff, blocks = _covariance(prob, x, run, uncertainty, n_boot, seed, loss, fs,
                                          warnings)
    est = _estimate(prob, x, cov_full, n_eff, blocks, method, arm_length_m, a, run, scale,
                    floor, loss, uncertainty, sol, len(starts), warnings, notes, thr, sessions,
                    data)
    _limb_results(est, data, ok, x, cov_full, gterm, grav_model, limb_mass_kg, limb_com_m,
                  weigh_angle_deg, fit_zero)
    est.problems, more = check(est, data.reference_nm[ok] if method == "reference" else None, a,
                               _moving(data, ok))
    est.warnings.extend(more)
    _fit_checks(est, prob, x, run, gterm, loss, fs, grav_model, weigh_angle_deg, a)
    return est


def _gravity_term(method, grav_model, limb_mass_kg, limb_com_m, weigh_angle_deg,
                  fit_mgl) -> M.GravityTerm | None:
    """The limb's weight in a reference fit (given, or fitted from the example limb)."""
    if method != "reference" or (limb_mass_kg is None and not fit_mgl):
        return None
    mass, com = (limb_mass_kg, limb_com_m) if limb_mass_kg is not None else EXAMPLE_LIMB
    return M.GravityTerm(mgl_nm=float(mass * G * com), model=grav_model,
                         weigh_angle_rad=math.radians(weigh_angle_deg or 0.0), fit=fit_mgl)


def _solve(prob, starts, loss, fs, max_nfev, where) -> M.Solution:
    """The fit from every start; FitError when it ran to the bound E → 1."""
    sol = M.solve(prob, starts, loss=loss, f_scale=fs, max_nfev=max_nfev)
    if sol.x[0] >= M.E_FAIL:
        raise FitError(f"the {prob.method} fit ran to the bound E → 1 (E = {sol.x[0]:.3f}: the "
                       "joint centre at the pad): the data do not follow the offset model; check "
                       "the reference torque's units and sign and the angle frame", path=where)
    return sol


def _fit_checks(est, prob, x, run, gterm, loss, fs, grav_model, weigh_angle_deg, a) -> None:
    """The limb's weight (unmodelled, or m·g·l_G fitted) and the residual's shape."""
    if est.method == "reference" and gterm is None:
        gravity_hint(est, prob, run, loss, fs, grav_model, weigh_angle_deg)
    if gterm is not None and gterm.fit:
        mgl_checks(est)
    if gterm is None and not est.gravity.get("residual_looks_like_gravity"):
        shape_checks(est, prob, x, run, loss=loss, f_scale=fs, alpha_rad=a)


def _check_options(method, loss, uncertainty, arm_length_m) -> None:
    """The options of :func:`estimate_offset` on their own (UsageError)."""
    if method not in ("auto", *METHOD_NAMES):
        raise UsageError(f"`method` {method!r}: choose auto, reference, limb-angle or gravity")
    if loss not in LOSSES:
        raise UsageError(f"`loss` {loss!r}: choose {', '.join(LOSSES)}")
    if uncertainty not in ("ess", "bootstrap"):
        raise UsageError(f"`uncertainty` {uncertainty!r}: choose ess or bootstrap")
    if not (arm_length_m > 0 and math.isfinite(arm_length_m)):
        raise UsageError(f"arm length {arm_length_m!r} m: must be a positive number")


def _usable(data: Pooled, sessions, method, min_reference_nm, where, notes, warnings):
    """The samples the method can use, and the reference threshold (reference method).

    Raises
    ------
    InputError
        Too few usable samples, or a constant arm angle.
    """
    ok = np.isfinite(data.alpha_rad) & np.isfinite(data.reading_nm)
    thr = None
    if method == "reference":
        ref = data.reference_nm
        ok &= np.isfinite(ref)
        thr = default_min_reference(ref) if min_reference_nm is None else float(min_reference_nm)
        ok &= np.abs(ref) > thr
        if ok.sum() < 10:
            raise InputError(f"fewer than 10 samples with a reference torque above {thr:.3g} N·m: "
                             "nothing to calibrate against", path=where)
    elif method == "limb-angle":
        ok = np.isfinite(data.alpha_rad) & np.isfinite(data.beta_rad)
    else:
        ok = _passive_samples(data, sessions, ok, notes, warnings)
    n_bad = int((~(np.isfinite(data.alpha_rad) & np.isfinite(data.reading_nm))).sum())
    if n_bad:
        warnings.append(warning("calibrate.missing_samples", f"{n_bad} samples with a missing "
                                "angle or torque were left out", value=n_bad))
    if ok.sum() < 10:
        raise InputError("fewer than 10 usable samples", path=where)
    a = data.alpha_rad[ok]
    if float(np.ptp(a)) < math.radians(0.5):
        raise InputError(f"the arm angle is constant ({math.degrees(float(np.median(a))):.1f}°) "
                         "in every usable sample: one angle cannot give E and φ; record holds at "
                         "≥ 5 angles spread over ≥ 60°", path=where)
    return ok, thr


def _passive_samples(data: Pooled, sessions, ok, notes, warnings) -> np.ndarray:
    """Gravity method: the slow samples outside the acceleration ramps."""
    dropped = ok & (np.abs(data.alpha_ddot) > GRAVITY_MAX_ACCEL)
    if n := int(dropped.sum()):
        notes.append(note("calibrate.ramp_samples_left_out", f"gravity: {n} samples of "
                          f"acceleration ramps left out (|α̈| > {GRAVITY_MAX_ACCEL} rad/s²: "
                          "limb inertia)", value=n))
    ok = ok & ~dropped
    fast = ok & (np.abs(data.alpha_dot) > GRAVITY_MAX_SPEED)
    if n := int(fast.sum()):
        notes.append(note("calibrate.fast_samples_left_out", f"gravity: {n} samples faster "
                          f"than {math.degrees(GRAVITY_MAX_SPEED):.0f} °/s left out (the method "
                          "needs a slow passive sweep; fast movements are likely active)",
                          value=n))
    for s in sessions:
        if s.gravity_corrected and s.dialect not in ("simulated", "plain"):
            warnings.append(warning("calibrate.gravity_correction_on", "the file says the "
                                    "ergometer's gravity correction was on; the gravity method "
                                    "needs it off").prefixed(f"{_source_name(s, 0)}: "))
    return ok & ~fast


def _problem(data: Pooled, ok, method, fit_zero, gterm, where):
    """The method's fit problem, and the series its noise floor is read from."""
    a = data.alpha_rad[ok]
    if method == "reference":
        prob = M.reference_problem(a, data.reference_nm[ok], data.reading_nm[ok], gravity=gterm)
        return prob, data.reading_nm[ok]
    if method == "limb-angle":
        return M.limb_angle_problem(a, data.beta_rad[ok], fit_zero=fit_zero), data.beta_rad[ok]
    try:
        prob = M.gravity_problem(a, data.reading_nm[ok])
    except FitError as exc:
        raise FitError(exc.message, path=where) from None
    return prob, data.reading_nm[ok]


def _covariance(prob, x, run, uncertainty, n_boot, seed, loss, fs, warnings):
    """(covariance of all parameters, n_eff, bootstrap block lengths or None)."""
    if uncertainty == "ess":
        cov_full, n_eff = ess_covariance(prob.residual, x, run, prob.lower, loss)
        return cov_full, n_eff, None
    cov_full, draws, blocks = _bootstrap(prob, x, run, n_boot=n_boot, seed=seed, loss=loss,
                                         f_scale=fs)
    _, n_eff = ess_covariance(prob.residual, x, run, prob.lower, loss)
    if len(draws) < 0.8 * n_boot:
        warnings.append(warning("calibrate.bootstrap_refits_failed", f"only {len(draws)} of "
                                f"{n_boot} bootstrap refits converged", value=len(draws)))
    return cov_full, n_eff, blocks


def _estimate(prob, x, cov_full, n_eff, blocks, method, arm_length_m, a, run, scale, floor,
              loss, uncertainty, sol, n_starts, warnings, notes, thr, sessions,
              data) -> OffsetEstimate:
    """The :class:`OffsetEstimate` of a solved fit (E, φ and their 95 % intervals)."""
    res = prob.residual(x)
    J = np.diag([1.0, 180 / math.pi])
    cov = J @ cov_full[:2, :2] @ J
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    corr = float(cov[0, 1] / (sd[0] * sd[1])) if sd[0] > 0 and sd[1] > 0 else 0.0
    E = float(x[0])
    phi = float(M.wrap_deg(math.degrees(x[1])))
    return OffsetEstimate(
        method=method, E=E, phi_deg=phi, cov=cov, arm_length_m=float(arm_length_m),
        E_interval=(float(E - Z95 * sd[0]), float(E + Z95 * sd[0])),
        phi_interval_deg=(float(phi - Z95 * sd[1]), float(phi + Z95 * sd[1])),
        n_samples=int(a.size), n_eff=float(n_eff),
        residual_rms=float(np.sqrt(np.mean(res ** 2))) * scale, noise_floor=floor,
        residual_unit="deg" if method == "limb-angle" else "N·m", loss=loss,
        uncertainty="effective-sample-size" if uncertainty == "ess" else "moving-block-bootstrap",
        alpha_used_rad=a, residual=res * scale, observed=prob.observed * scale,
        fitted=prob.model_values(x) * scale, run_used=run, correlation=corr,
        starts=n_starts, start_costs=sol.all_costs, full_cov=cov_full, names=prob.names,
        warnings=warnings, notes=notes, block_lengths=blocks, min_reference_nm=thr,
        frame=dict(getattr(sessions[0], "frame", {}) or {}),
        sources=list(data.names))


def _limb_results(est, data, ok, x, cov_full, gterm, grav_model, limb_mass_kg, limb_com_m,
                  weigh_angle_deg, fit_zero) -> None:
    """m·g·l_G and its interval, the gravity record, the β zero: onto ``est``."""
    method = est.method
    if method == "gravity" or (gterm is not None and gterm.fit):
        sg = math.sqrt(max(cov_full[2, 2], 0))
        est.mgl_nm = float(x[2])
        est.mgl_interval_nm = (float(x[2] - Z95 * sg), float(x[2] + Z95 * sg))
    if method == "gravity" and limb_mass_kg is not None:
        given = limb_mass_kg * G * limb_com_m
        est.notes.append(note("calibrate.limb_given_unused",
                              f"gravity: the sweep fits m·g·l_G itself ({x[2]:.2f} N·m); the "
                              f"limb given is {given:.2f} N·m (not used in the fit)",
                              value=float(x[2])))
    if method == "reference":
        est.gravity = gravity_record(gterm, limb_mass_kg, limb_com_m, weigh_angle_deg, x)
        if gterm is None:
            est.gravity.update(unmodelled_gravity(data.alpha_rad[ok], data.reference_nm[ok], x,
                                                  grav_model, weigh_angle_deg))
    if method == "limb-angle" and fit_zero:
        est.notes.append(note("calibrate.beta_zero", f"β channel zero offset: "
                              f"{math.degrees(x[2]):.2f}°", value=float(x[2])))


def _bootstrap(prob, x, run, *, n_boot, seed, loss, f_scale):
    """Moving-block bootstrap of a calibration fit: each refit starts at the estimate."""
    def refit(obs):
        boot = M.Problem(prob.method, prob.names, lambda xx: prob.residual(xx, obs=obs),
                         prob.model_values, obs, x, prob.lower, prob.upper, prob.unit)
        return M.solve(boot, [x], loss=loss, f_scale=f_scale).x

    def unwrap(d, x0):
        d[1] = x0[1] + M.wrap_rad(d[1] - x0[1])
        return d

    return block_bootstrap_covariance(prob.model_values(x), -prob.residual(x), run, refit, x,
                                      n_boot=n_boot, seed=seed, unwrap=unwrap)


def _moving(data: Pooled, ok: np.ndarray) -> np.ndarray:
    """Samples inside a sweep of the segmentation (:func:`isocorrect.segment.motion_direction`),
    from the angle, run by run."""
    out = np.zeros(ok.sum(), bool)
    a, t, run = data.alpha_rad[ok], data.time_s[ok], data.run[ok]
    for k in np.unique(run):
        sel = run == k
        if sel.sum() < 3:
            continue
        tt = t[sel]
        if np.all(np.diff(tt) > 0):
            out[sel] = motion_direction(tt, derivative(a[sel], tt)) != 0
    return out
