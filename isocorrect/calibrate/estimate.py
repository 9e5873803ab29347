"""``estimate_offset``: E and φ (and m·g·l_G) from calibration runs, with checks.

Pipeline: pool the runs (one file per isometric angle is fine) → pick the
samples the method can use → linear start → the model's fit from several
starts (:mod:`isocorrect.calibrate.problems`, on :class:`~isocorrect.model.Model`
and :mod:`isocorrect.fit`) → covariance that allows for correlated residuals
(:mod:`isocorrect.fit.covariance`) → identifiability checks
(:mod:`isocorrect.calibrate.identify`).

Noise floor (reported next to the residual RMS): the robust scatter of the
fit residual about a local quadratic (Savitzky–Golay, 0.2 s window) in each
run, ``σ = 1.4826·MAD / √(1 − h₀)`` with h₀ the filter's centre weight,
pooled over runs. It removes anything smooth (signal, slow model misfit) and
keeps the sensor noise; right for white noise, somewhat low for noise
filtered below ~5 Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from isocorrect.calibrate import problems as M
from isocorrect.calibrate.schema import OffsetNumbers
from isocorrect.fit.covariance import Z95, block_bootstrap_covariance, ess_covariance
from isocorrect.geometry import Geometry
from isocorrect.effects.gravity import GRAVITY_MODELS, LIMB_MODELS
from isocorrect.errors import FitError, InputError, UsageError
from isocorrect.segment import motion_direction
from isocorrect.signal.derivative import derivative
from isocorrect.units import G

METHOD_NAMES = ("reference", "limb-angle", "gravity")
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
#: Gravity method: samples with |α̈| above this are dropped (limb inertia in the ramps), rad/s².
GRAVITY_MAX_ACCEL = 0.5
#: Gravity method: only slow samples are used (a passive sweep), rad/s (60 °/s). Faster
#: movements in the same file (e.g. an eccentric set after a CPM sweep) are likely active.
GRAVITY_MAX_SPEED = math.radians(60.0)
#: The example limb a report uses to size an unmodelled gravity residual: a shank and
#: foot, 4.5 kg at 20 cm from the knee (docs/physics.md §5: ΔG_max ≈ m g l_G E = 0.9 N·m at E = 10 %).
EXAMPLE_LIMB = (4.5, 0.20)
#: The ergometer's gravity models a calibration can carry, in words.
GRAVITY_WORDS = {m: GRAVITY_MODELS[m] for m in LIMB_MODELS}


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
                             "method needs the known joint torque; use --method limb-angle or "
                             "gravity, or map the column with --column reference_torque=NAME", path=nm)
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
    """Robust high-frequency scatter of ``values`` per run, pooled (see module docstring).

    Each run's scatter is :func:`isocorrect.signal.noise.estimate_noise_sd`
    (a 0.2 s quadratic Savitzky–Golay residual); runs are pooled by sample count.
    """
    from isocorrect.signal.noise import estimate_noise_sd

    num, den = 0.0, 0
    for k in np.unique(run):
        sel = run == k
        v = values[sel]
        t = time_s[sel]
        if v.size < 9:
            continue
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.01
        sd = estimate_noise_sd(v, 1.0 / dt if dt > 0 else 100.0, window_s=0.2, order=2)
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
    problems: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    block_lengths: list[int] | None = None
    min_reference_nm: float | None = None
    frame: dict[str, Any] = field(default_factory=dict)
    sources: list[str] = field(default_factory=list)
    #: How the limb's weight entered the fit (reference method): ``modelled``, ``model``
    #: (the ergometer's gravity model), ``limb_mass_kg``, ``limb_com_m``, ``mgl_nm``,
    #: ``fitted`` (m·g·l_G free), ``weigh_angle_deg``; or, when not modelled, the size
    #: of what an example limb would leave (``example_*``).
    gravity: dict[str, Any] = field(default_factory=dict)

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
        if self.block_lengths is not None:
            out["block_lengths"] = list(self.block_lengths)
        return out

    def to_calibration(self, provenance: dict[str, Any] | None = None):
        """The :class:`~isocorrect.calibrate.schema.Calibration` to write."""
        from isocorrect.calibrate.schema import Calibration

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
    arm_length_m : float
        Axis-to-pad distance l_e, m (for d = E·l_e).
    loss : {"linear", "soft_l1", "huber", "cauchy"}
        Robust losses down-weight outliers (residual scale ``f_scale``,
        default 3 × the noise floor).
    min_reference_nm : float, optional
        Reference method: samples with |C_ref| below it are not used
        (default :func:`default_min_reference`).
    uncertainty : {"ess", "bootstrap"}
        Effective-sample-size covariance or moving-block bootstrap.
    n_boot, seed : int
        Bootstrap replicates and random seed.
    fit_zero : bool
        Limb-angle method: also fit a constant zero offset of the β channel.
    n_phi_starts : int
        Extra starts on a ring of φ values.
    max_nfev : int, optional
        Evaluation budget per start.
    limb_mass_kg, limb_com_m : float, optional
        Reference method: the limb on the pad (mass, kg; joint centre to its
        centre of mass, m). The fit is then the forward model offset+gravity
        with m·g·l_G held, ``R = V·(C_ref − m g l_G cos β) − G_erg(α)``, so the
        gravity residual follows E and φ (:func:`~isocorrect.calibrate.problems.reading_with_gravity`).
        Without them the weight is not modelled, and the estimate says how far an
        example limb (:data:`EXAMPLE_LIMB`) would move E and φ.
    gravity_model : {"none", "perfect", "weigh"}, optional
        The ergometer's gravity model in the runs. Default: ``none`` when every
        run says it is not gravity-corrected, else ``perfect`` (as ``apply``);
        ``weigh`` when only ``weigh_angle_deg`` is given. The gravity method
        needs ``none`` (a sweep with the correction off).
    weigh_angle_deg : float, optional
        Arm angle of the ergometer's one-angle weighing (``weigh``), model frame.
    fit_mgl : bool
        Reference method: fit m·g·l_G as a third parameter (start: the limb
        given, else the example limb). Identifiable only when the gravity term
        does not mimic the offset term: several torque levels, or a wide range.

    Returns
    -------
    OffsetEstimate
        Check :attr:`OffsetEstimate.problems`: non-empty means E and φ are not
        identifiable from these runs (the CLI then refuses to write a file).

    Raises
    ------
    InputError
        Missing channel, constant angle, too few usable samples.
    FitError
        The fit did not converge, or ran to the bound E → 1.
    UsageError
        Unknown method, loss or uncertainty option; a limb mass without its
        centre of mass; a gravity model the method cannot use.
    """
    from isocorrect.calibrate.identify import check, plausibility_warnings

    if method not in ("auto", *METHOD_NAMES):
        raise UsageError(f"--method {method!r}: choose auto, reference, limb-angle or gravity")
    if loss not in LOSSES:
        raise UsageError(f"--loss {loss!r}: choose {', '.join(LOSSES)}")
    if uncertainty not in ("ess", "bootstrap"):
        raise UsageError(f"--uncertainty {uncertainty!r}: choose ess or bootstrap")
    if not (arm_length_m > 0 and math.isfinite(arm_length_m)):
        raise UsageError(f"arm length {arm_length_m!r} m: must be a positive number")
    notes: list[str] = []
    warnings: list[str] = plausibility_warnings(arm_length_m, limb_mass_kg, limb_com_m)
    if method == "auto":
        method, why = choose_method(sessions)
        notes.append(f"method: {method} (auto: {why})")
    grav_model, grav_note = resolve_gravity(sessions, method, gravity_model, weigh_angle_deg,
                                            limb_mass_kg, limb_com_m, fit_mgl)
    if grav_note:
        notes.append(grav_note)
    need = {"reference": "reference", "limb-angle": "limb"}.get(method)
    data = pool(sessions, need)
    where = data.names[0] if len(data.names) == 1 else f"{len(data.names)} runs"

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
        dropped = ok & (np.abs(data.alpha_ddot) > GRAVITY_MAX_ACCEL)
        if dropped.any():
            notes.append(f"gravity: {int(dropped.sum())} samples of acceleration ramps left out "
                         f"(|α̈| > {GRAVITY_MAX_ACCEL} rad/s²: limb inertia)")
        ok &= ~dropped
        fast = ok & (np.abs(data.alpha_dot) > GRAVITY_MAX_SPEED)
        if fast.any():
            notes.append(f"gravity: {int(fast.sum())} samples faster than "
                         f"{math.degrees(GRAVITY_MAX_SPEED):.0f} °/s left out (the method needs "
                         "a slow passive sweep; fast movements are likely active)")
        ok &= ~fast
        for s in sessions:
            if s.gravity_corrected and s.dialect not in ("simulated", "plain"):
                warnings.append(f"{_source_name(s, 0)}: the file says the ergometer's gravity "
                                "correction was on; the gravity method needs it off")
    n_bad = int((~(np.isfinite(data.alpha_rad) & np.isfinite(data.reading_nm))).sum())
    if n_bad:
        warnings.append(f"{n_bad} samples with a missing angle or torque were left out")
    if ok.sum() < 10:
        raise InputError("fewer than 10 usable samples", path=where)
    a = data.alpha_rad[ok]
    span = float(np.ptp(a))
    if span < math.radians(0.5):
        raise InputError(f"the arm angle is constant ({math.degrees(float(np.median(a))):.1f}°) "
                         "in every usable sample: one angle cannot give E and φ; record holds at "
                         "≥ 5 angles spread over ≥ 60°", path=where)
    run = data.run[ok]
    t = data.time_s[ok]
    gterm = None
    if method == "reference" and (limb_mass_kg is not None or fit_mgl):
        mass, com = ((limb_mass_kg, limb_com_m) if limb_mass_kg is not None else EXAMPLE_LIMB)
        gterm = M.GravityTerm(mgl_nm=float(mass * G * com), model=grav_model,
                              weigh_angle_rad=math.radians(weigh_angle_deg or 0.0), fit=fit_mgl)
    if method == "reference":
        prob = M.reference_problem(a, data.reference_nm[ok], data.reading_nm[ok], gravity=gterm)
        obs_for_floor = data.reading_nm[ok]
    elif method == "limb-angle":
        prob = M.limb_angle_problem(a, data.beta_rad[ok], fit_zero=fit_zero)
        obs_for_floor = data.beta_rad[ok]
    else:
        try:
            prob = M.gravity_problem(a, data.reading_nm[ok])
        except FitError as exc:
            raise FitError(exc.message, path=where) from None
        obs_for_floor = data.reading_nm[ok]
    scale = 1.0 if method != "limb-angle" else 180 / math.pi
    floor = noise_floor(obs_for_floor, t, run) * scale
    fs = f_scale if f_scale is not None else (3 * floor / scale if floor > 0 else 1.0)
    starts = prob.starts(n_phi_starts)
    sol = M.solve(prob, starts, loss=loss, f_scale=fs, max_nfev=max_nfev)
    x = sol.x
    if x[0] >= M.E_FAIL:
        raise FitError(f"the {method} fit ran to the bound E → 1 (E = {x[0]:.3f}: the joint "
                       "centre at the pad): the data do not follow the offset model; check the "
                       "reference torque's units and sign and the angle frame", path=where)
    # E = 0 is a fold: reflect onto E ≥ 0 with φ + π never needed (E bounded ≥ 0)
    if uncertainty == "ess":
        cov_full, n_eff = ess_covariance(prob.residual, x, run, prob.lower, loss)
        blocks = None
    else:
        cov_full, draws, blocks = _bootstrap(prob, x, run, n_boot=n_boot, seed=seed, loss=loss,
                                             f_scale=fs)
        _, n_eff = ess_covariance(prob.residual, x, run, prob.lower, loss)
        if len(draws) < 0.8 * n_boot:
            warnings.append(f"only {len(draws)} of {n_boot} bootstrap refits converged")
    res = prob.residual(x)
    J = np.diag([1.0, 180 / math.pi])
    cov = J @ cov_full[:2, :2] @ J
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    corr = float(cov[0, 1] / (sd[0] * sd[1])) if sd[0] > 0 and sd[1] > 0 else 0.0
    E = float(x[0])
    phi = float(M.wrap_deg(math.degrees(x[1])))
    est = OffsetEstimate(
        method=method, E=E, phi_deg=phi, cov=cov, arm_length_m=float(arm_length_m),
        E_interval=(float(E - Z95 * sd[0]), float(E + Z95 * sd[0])),
        phi_interval_deg=(float(phi - Z95 * sd[1]), float(phi + Z95 * sd[1])),
        n_samples=int(a.size), n_eff=float(n_eff),
        residual_rms=float(np.sqrt(np.mean(res ** 2))) * scale, noise_floor=floor,
        residual_unit="deg" if method == "limb-angle" else "N·m", loss=loss,
        uncertainty="effective-sample-size" if uncertainty == "ess" else "moving-block-bootstrap",
        alpha_used_rad=a, residual=res * scale, observed=prob.observed * scale,
        fitted=prob.model_values(x) * scale, run_used=run, correlation=corr,
        starts=len(starts), start_costs=sol.all_costs, full_cov=cov_full, names=prob.names,
        warnings=warnings, notes=notes, block_lengths=blocks, min_reference_nm=thr,
        frame=dict(getattr(sessions[0], "frame", {}) or {}),
        sources=list(data.names))
    if method == "gravity" or (gterm is not None and gterm.fit):
        sg = math.sqrt(max(cov_full[2, 2], 0))
        est.mgl_nm = float(x[2])
        est.mgl_interval_nm = (float(x[2] - Z95 * sg), float(x[2] + Z95 * sg))
    if method == "gravity" and limb_mass_kg is not None:
        given = limb_mass_kg * G * limb_com_m
        est.notes.append(f"gravity: the sweep fits m·g·l_G itself ({x[2]:.2f} N·m); the limb "
                         f"given is {given:.2f} N·m (not used in the fit)")
    if method == "reference":
        est.gravity = _gravity_record(gterm, limb_mass_kg, limb_com_m, weigh_angle_deg, x)
        if gterm is None:
            est.gravity.update(unmodelled_gravity(a, data.reference_nm[ok], x, grav_model,
                                                  weigh_angle_deg))
    if method == "limb-angle" and fit_zero:
        est.notes.append(f"β channel zero offset: {math.degrees(x[2]):.2f}°")
    ref_for_check = data.reference_nm[ok] if method == "reference" else None
    est.problems, more = check(est, ref_for_check, data.alpha_rad[ok], _moving(data, ok))
    est.warnings.extend(more)
    if method == "reference" and gterm is None:
        _gravity_hint(est, prob, run, loss, fs, grav_model, weigh_angle_deg)
    if gterm is not None and gterm.fit:
        _mgl_checks(est)
    return est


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


def check_gravity_options(limb_mass_kg=None, limb_com_m=None, gravity_model=None,
                          weigh_angle_deg=None) -> str | None:
    """Check the limb and gravity options on their own (before any file is read).

    Returns
    -------
    str or None
        The gravity model, lower-cased.

    Raises
    ------
    UsageError
        Unknown model; a limb mass without its centre of mass (or the
        reverse); a limb value that is not positive; a weighing angle with the
        limb nearly vertical (``weigh`` cannot scale it by cos α).
    """
    if (limb_mass_kg is None) != (limb_com_m is None):
        raise UsageError("--limb-mass-kg and --limb-com-cm go together (the limb's weight "
                         "about the joint is m·g·l_G)")
    for name, v, k in (("--limb-mass-kg", limb_mass_kg, 1.0), ("--limb-com-cm", limb_com_m, 100.0)):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise UsageError(f"{name} {k * v:g}: must be positive")
    if gravity_model is not None:
        gravity_model = str(gravity_model).strip().lower()
        if gravity_model not in LIMB_MODELS:
            raise UsageError(f"--gravity {gravity_model!r}: choose {', '.join(LIMB_MODELS)}")
    if gravity_model == "weigh" or (gravity_model is None and weigh_angle_deg is not None):
        aw = 0.0 if weigh_angle_deg is None else float(weigh_angle_deg)
        if abs(math.cos(math.radians(aw))) < 0.05:
            raise UsageError(f"--weigh-angle-deg {aw:g}: a weighing with the limb nearly "
                             "vertical cannot be scaled by cos α; weigh nearer horizontal")
    return gravity_model


def resolve_gravity(sessions, method, gravity_model, weigh_angle_deg, limb_mass_kg,
                    limb_com_m, fit_mgl) -> tuple[str, str | None]:
    """The ergometer's gravity model for the fit, and a note saying why.

    Default as ``apply``: ``none`` when every run says its reading is not
    gravity-corrected, ``weigh`` when only a weighing angle is given,
    ``perfect`` otherwise.

    Raises
    ------
    UsageError
        As :func:`check_gravity_options`; a gravity model other than ``none``,
        or ``fit_mgl``, for the gravity method.
    """
    gravity_model = check_gravity_options(limb_mass_kg, limb_com_m, gravity_model,
                                          weigh_angle_deg)
    if method == "gravity":
        if gravity_model not in (None, "none"):
            raise UsageError(f"--gravity {gravity_model}: the gravity method fits a passive "
                             "sweep recorded with the ergometer's gravity correction off "
                             "(--gravity none)")
        if fit_mgl:
            raise UsageError("--fit-limb-weight is for the reference method; the gravity "
                             "method always fits m·g·l_G")
        return "none", None
    if method == "limb-angle":
        if limb_mass_kg is not None or gravity_model is not None or fit_mgl:
            return "none", ("limb-angle: the limb's weight does not enter the fit (β follows "
                            "from the geometry alone); the limb options are not used")
        return "none", None
    why = None
    if gravity_model is None:
        if weigh_angle_deg is not None:
            gravity_model, why = "weigh", "--weigh-angle-deg given"
        elif sessions and all(getattr(s, "gravity_corrected", None) is False for s in sessions):
            gravity_model, why = "none", "the runs say they are not gravity-corrected"
        else:
            says = [getattr(s, "gravity_corrected", None) for s in sessions]
            gravity_model = "perfect"
            why = ("the runs say they are gravity-corrected" if all(v is True for v in says)
                   else "assumed: the runs do not say whether the ergometer removed the "
                   "limb's weight; --gravity none|weigh states it")
    if limb_mass_kg is None and not fit_mgl:
        return gravity_model, None
    return gravity_model, f"gravity: {GRAVITY_WORDS[gravity_model]} ({why or 'as given'})"


def _gravity_record(gterm, limb_mass_kg, limb_com_m, weigh_angle_deg, x) -> dict[str, Any]:
    if gterm is None:
        return {"modelled": False}
    rec: dict[str, Any] = {
        "modelled": True, "model": gterm.model, "fitted": bool(gterm.fit),
        "limb_mass_kg": None if limb_mass_kg is None else float(limb_mass_kg),
        "limb_com_m": None if limb_com_m is None else float(limb_com_m),
        "mgl_nm": float(x[2]) if gterm.fit else float(gterm.mgl_nm)}
    if gterm.model == "weigh":
        rec["weigh_angle_deg"] = float(weigh_angle_deg or 0.0)
    return rec


def unmodelled_gravity(alpha_rad, reference_nm, x, model, weigh_angle_deg=None,
                       limb=EXAMPLE_LIMB) -> dict[str, Any]:
    """What an unmodelled limb weight could do to this reference fit.

    The reading the fitted (E, φ) and the example limb would give
    (:func:`~isocorrect.calibrate.problems.reading_with_gravity`, the same
    ergometer gravity model) is refitted without gravity; the shift of the
    refit from (E, φ) is the bias such a limb would cause, and the largest
    |R_with − V·C_ref| the size of the term left out.

    Returns
    -------
    dict
        ``example_limb_mass_kg``, ``example_limb_com_m``, ``example_model``,
        ``example_peak_nm``, ``example_dE``, ``example_dphi_deg``.
    """
    mass, com = limb
    mgl = mass * G * com
    a = np.asarray(alpha_rad, float)
    c = np.asarray(reference_nm, float)
    aw = math.radians(weigh_angle_deg or 0.0)
    synth = M.reading_with_gravity(a, c, x[0], x[1], mgl, model, aw)
    V = Geometry.at(a, x[0], x[1], 1.0).V
    prob = M.reference_problem(a, c, synth)
    try:
        sol = M.solve(prob, [np.asarray(x[:2], float)])
        dE = float(sol.x[0] - x[0])
        dphi = float(M.wrap_deg(math.degrees(sol.x[1] - x[1])))
    except FitError:
        dE = dphi = float("nan")
    return {"example_limb_mass_kg": mass, "example_limb_com_m": com, "example_model": model,
            "example_peak_nm": float(np.max(np.abs(synth - V * c))),
            "example_dE": dE, "example_dphi_deg": dphi}


def _gravity_hint(est, prob, run, loss, fs, model, weigh_angle_deg) -> None:
    """Reference fit without a limb: say the weight is not modelled and how much it
    could matter; suggest the limb options when the residual looks like it."""
    g = est.gravity
    mass, com = g["example_limb_mass_kg"], g["example_limb_com_m"]
    e_half = 0.5 * (est.E_interval[1] - est.E_interval[0])
    phi_half = 0.5 * (est.phi_interval_deg[1] - est.phi_interval_deg[0])
    size = (f"a {mass:g} kg limb at {100 * com:g} cm ({GRAVITY_WORDS[model]}) would leave up to "
            f"{g['example_peak_nm']:.2g} N·m here and move E by {100 * g['example_dE']:+.2f} "
            f"% points and φ by {g['example_dphi_deg']:+.1f}°")
    opts = ("--limb-mass-kg and --limb-com-cm (and --gravity none|perfect|weigh if the "
            "ergometer did not weigh perfectly)")
    # does the residual look like it? refit with m·g·l_G free
    looks = None
    try:
        gt = M.GravityTerm(mgl_nm=mass * G * com, model=model,
                           weigh_angle_rad=math.radians(weigh_angle_deg or 0.0), fit=True)
        p3 = M.reference_problem(prob.extra["alpha_rad"], prob.extra["reference_nm"],
                                 prob.observed, gravity=gt)
        sol = M.solve(p3, [np.array([est.E, math.radians(est.phi_deg), gt.mgl_nm]),
                           np.array([est.E, math.radians(est.phi_deg), 0.0])],
                      loss=loss, f_scale=fs)
        cov3, _ = ess_covariance(p3.residual, sol.x, run, p3.lower, loss)
        se = math.sqrt(max(cov3[2, 2], 0.0))
        mgl, lo, hi = float(sol.x[2]), float(sol.x[2] - Z95 * se), float(sol.x[2] + Z95 * se)
        plausible = 0.0 < mgl < 15.0 * G * 0.5
        if lo > 0 and plausible:
            looks = (mgl, lo, hi, float(sol.x[0]), float(M.wrap_deg(math.degrees(sol.x[1]))))
    except (FitError, np.linalg.LinAlgError, ValueError):
        pass
    g["residual_looks_like_gravity"] = looks is not None
    if looks is not None:
        mgl, lo, hi, E3, phi3 = looks
        g.update(free_mgl_nm=mgl, free_mgl_interval_nm=[lo, hi])
        est.warnings.append(
            f"the residual has the shape of an unmodelled limb weight: with m·g·l_G free the "
            f"fit gives m·g·l_G = {mgl:.2f} N·m [{lo:.2f}, {hi:.2f}] (a {mass:g} kg limb at "
            f"{100 * com:g} cm is {mass * G * com:.2f} N·m) and E = {100 * E3:.2f} %, "
            f"φ = {phi3:.1f}°; give the limb with {opts}")
    else:
        big = abs(g["example_dE"]) > 0.5 * e_half or abs(g["example_dphi_deg"]) > 0.5 * phi_half
        est.notes.append(f"gravity: the limb's weight is not modelled (no --limb-mass-kg); {size}"
                         + (f", comparable to the 95 % interval: if a limb was on the pad give "
                            f"{opts}" if big else " (small against the interval)"))


def _mgl_checks(est) -> None:
    """m·g·l_G fitted: is it pinned, and is it a limb?"""
    lo, hi = est.mgl_interval_nm
    i = est.names.index("mgl_nm")
    c = est.full_cov
    sd = np.sqrt(np.clip(np.diag(c), 0, None))
    corr_e = float(c[0, i] / (sd[0] * sd[i])) if sd[0] > 0 and sd[i] > 0 else 0.0
    est.gravity["corr_E_mgl"] = corr_e
    if abs(corr_e) > 0.95:
        est.problems.append(f"m·g·l_G and E are entangled (correlation {corr_e:+.3f}): the run "
                            "cannot tell the limb's weight from the offset; give the limb "
                            "(--limb-mass-kg, --limb-com-cm) instead of --fit-limb-weight, or "
                            "record holds at two or more torque levels")
    elif lo <= 0 <= hi:
        est.warnings.append(f"m·g·l_G = {est.mgl_nm:.2f} N·m [{lo:.2f}, {hi:.2f}] is "
                            "indistinguishable from 0: this run does not weigh the limb")
    if est.mgl_nm < 0 and hi < 0:
        est.warnings.append(f"m·g·l_G = {est.mgl_nm:.2f} N·m is negative: not a limb's weight; "
                            "check --gravity and the angle frame")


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
