"""Checks of a calibration fit beyond its size: the limb's weight, m·g·l_G, the residual's shape.

- the limb and gravity options (:func:`check_gravity_options`, :func:`resolve_gravity`);
- an unmodelled limb weight and a fitted m·g·l_G (:func:`gravity_hint`, :func:`mgl_checks`);
- sensor effects the offset model cannot make (:func:`shape_checks`): a torque-sensor gain
  error (a constant ratio) and an angle-encoder zero error (an angle shift of the limb's
  weight). The fit is repeated with the effect free; when it is clearly there, a warning
  names it, the intervals of E and φ are widened to cover both fits, and the run that
  would separate it is named.

See docs/commands/estimate-offset.md (warnings).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from isocorrect.calibrate import problems as M
from isocorrect.calibrate.identify import misfit_hint
from isocorrect.physics.effects.gravity import GRAVITY_MODELS, LIMB_MODELS
from isocorrect.errors import FitError, UsageError
from isocorrect.fit.covariance import Z95, ess_covariance
from isocorrect.physics.geometry import Geometry
from isocorrect.messages import Message, note, problem, warning
from isocorrect.units import G

#: The example limb a report uses to size an unmodelled gravity residual: a shank and
#: foot, 4.5 kg at 20 cm from the knee (docs/physics.md §5: ΔG_max ≈ m g l_G E = 0.9 N·m at E = 10 %).
EXAMPLE_LIMB = (4.5, 0.20)
#: The ergometer's gravity models a calibration can carry, in words.
GRAVITY_WORDS = {m: GRAVITY_MODELS[m] for m in LIMB_MODELS}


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
        raise UsageError("`limb_mass_kg` and `limb_com_m` go together (the limb's weight "
                         "about the joint is m·g·l_G)",
                         param="limb_com_m" if limb_com_m is None else "limb_mass_kg")
    for name, v, what in (("limb_mass_kg", limb_mass_kg, "the limb mass"),
                          ("limb_com_m", limb_com_m, "the limb's centre of mass")):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise UsageError(f"{what} must be positive", param=name, value=v)
    if gravity_model is not None:
        gravity_model = str(gravity_model).strip().lower()
        if gravity_model not in LIMB_MODELS:
            raise UsageError(f"`gravity_model` {gravity_model!r}: choose {', '.join(LIMB_MODELS)}")
    if gravity_model == "weigh" or (gravity_model is None and weigh_angle_deg is not None):
        aw = 0.0 if weigh_angle_deg is None else float(weigh_angle_deg)
        if abs(math.cos(math.radians(aw))) < 0.05:
            raise UsageError(f"`weigh_angle_deg` {aw:g}: a weighing with the limb nearly "
                             "vertical cannot be scaled by cos α; weigh nearer horizontal")
    return gravity_model


def resolve_gravity(sessions, method, gravity_model, weigh_angle_deg, limb_mass_kg,
                    limb_com_m, fit_mgl) -> tuple[str, Message | None]:
    """The ergometer's gravity model for the fit, and a note saying why.

    Default as ``apply``: ``none`` when every run says its reading is not
    gravity-corrected, ``weigh`` when only a weighing angle is given,
    ``perfect`` otherwise.

    Returns
    -------
    model : str
    note : Message or None
        Why that model (when a limb is given or m·g·l_G fitted), or that the limb-angle
        method does not use the limb options.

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
            raise UsageError(f"`gravity_model` {gravity_model}: the gravity method fits a "
                             "passive sweep recorded with the ergometer's gravity correction "
                             "off (`gravity_model` none)")
        if fit_mgl:
            raise UsageError("`fit_mgl` is for the reference method; the gravity "
                             "method always fits m·g·l_G")
        return "none", None
    if method == "limb-angle":
        if limb_mass_kg is not None or gravity_model is not None or fit_mgl:
            return "none", note("calibrate.limb_options_unused",
                                "limb-angle: the limb's weight does not enter the fit (β "
                                "follows from the geometry alone); the limb options are not "
                                "used")
        return "none", None
    why = None
    if gravity_model is None:
        if weigh_angle_deg is not None:
            gravity_model, why = "weigh", "`weigh_angle_deg` given"
        elif sessions and all(getattr(s, "gravity_corrected", None) is False for s in sessions):
            gravity_model, why = "none", "the runs say they are not gravity-corrected"
        else:
            says = [getattr(s, "gravity_corrected", None) for s in sessions]
            gravity_model = "perfect"
            why = ("the runs say they are gravity-corrected" if all(v is True for v in says)
                   else "assumed: the runs do not say whether the ergometer removed the "
                   "limb's weight; `gravity_model` none|weigh states it")
    if limb_mass_kg is None and not fit_mgl:
        return gravity_model, None
    return gravity_model, note("calibrate.gravity_model",
                               f"gravity: {GRAVITY_WORDS[gravity_model]} ({why or 'as given'})",
                               value=gravity_model)


def gravity_record(gterm, limb_mass_kg, limb_com_m, weigh_angle_deg, x) -> dict[str, Any]:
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


def gravity_hint(est, prob, run, loss, fs, model, weigh_angle_deg) -> None:
    """Reference fit without a limb: say the weight is not modelled and how much it
    could matter; suggest the limb options when the residual looks like it."""
    g = est.gravity
    mass, com = g["example_limb_mass_kg"], g["example_limb_com_m"]
    e_half = 0.5 * (est.E_interval[1] - est.E_interval[0])
    phi_half = 0.5 * (est.phi_interval_deg[1] - est.phi_interval_deg[0])
    size = (f"a {mass:g} kg limb at {100 * com:g} cm ({GRAVITY_WORDS[model]}) would leave up to "
            f"{g['example_peak_nm']:.2g} N·m here and move E by {100 * g['example_dE']:+.2f} "
            f"% points and φ by {g['example_dphi_deg']:+.1f}°")
    opts = ("`limb_mass_kg` and `limb_com_m` (and `gravity_model` none|perfect|weigh if the "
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
        est.warnings.append(warning(
            "calibrate.residual_like_limb_weight",
            f"the residual has the shape of an unmodelled limb weight: with m·g·l_G free the "
            f"fit gives m·g·l_G = {mgl:.2f} N·m [{lo:.2f}, {hi:.2f}] (a {mass:g} kg limb at "
            f"{100 * com:g} cm is {mass * G * com:.2f} N·m) and E = {100 * E3:.2f} %, "
            f"φ = {phi3:.1f}°; give the limb with {opts}", value=mgl))
    elif abs(g["example_dE"]) > 0.5 * e_half or abs(g["example_dphi_deg"]) > 0.5 * phi_half:
        est.notes.append(note(
            "calibrate.limb_weight_unmodelled",
            f"gravity: the limb's weight is not modelled (no `limb_mass_kg`); {size}, "
            f"comparable to the 95 % interval: if a limb was on the pad give {opts}",
            value=g["example_peak_nm"]))
    else:
        est.notes.append(note(
            "calibrate.limb_weight_unmodelled_small",
            f"gravity: the limb's weight is not modelled (no `limb_mass_kg`); {size} "
            "(small against the interval)", value=g["example_peak_nm"]))


def mgl_checks(est) -> None:
    """m·g·l_G fitted: is it pinned, and is it a limb?"""
    lo, hi = est.mgl_interval_nm
    i = est.names.index("mgl_nm")
    c = est.full_cov
    sd = np.sqrt(np.clip(np.diag(c), 0, None))
    corr_e = float(c[0, i] / (sd[0] * sd[i])) if sd[0] > 0 and sd[i] > 0 else 0.0
    est.gravity["corr_E_mgl"] = corr_e
    if abs(corr_e) > 0.95:
        est.problems.append(problem(
            "calibrate.mgl_entangled",
            f"m·g·l_G and E are entangled (correlation {corr_e:+.3f}): the run "
            "cannot tell the limb's weight from the offset; give the limb "
            "(`limb_mass_kg`, `limb_com_m`) instead of `fit_mgl`, or "
            "record holds at two or more torque levels", value=corr_e))
    elif lo <= 0 <= hi:
        est.warnings.append(warning(
            "calibrate.mgl_indistinguishable_from_zero",
            f"m·g·l_G = {est.mgl_nm:.2f} N·m [{lo:.2f}, {hi:.2f}] is "
            "indistinguishable from 0: this run does not weigh the limb", value=est.mgl_nm))
    if est.mgl_nm < 0 and hi < 0:
        est.warnings.append(warning(
            "calibrate.mgl_negative",
            f"m·g·l_G = {est.mgl_nm:.2f} N·m is negative: not a limb's weight; "
            "check `gravity_model` and the angle frame", value=est.mgl_nm))



#: A sensor effect is named when the fit with it free puts it this many SDs from zero
#: (its SD from the effective number of independent samples).
SHAPE_Z = 3.0
#: It explains the residual when the fit with it free leaves at most this × the noise floor.
SHAPE_FLOOR = 1.3
#: Not named, it is still noted when freeing it widens the interval of E or φ this much.
SHAPE_WIDER = 1.5

#: Per sensor effect: the parameter, its unit scale for the message, and the run that
#: would measure it apart from E and φ.
SENSOR_EFFECTS = {
    "torque_gain": ("torque_gain_error", "a known torque: hang a known weight on the arm at "
                    "several angles (or check the sensor with the ergometer's reference-torque "
                    "procedure) and correct with `effects` torque_gain and `params` "
                    "torque_gain_error=VALUE"),
    "angle_zero": ("angle_zero_deg", "a hold with the arm set level against a spirit level "
                   "(the encoder's zero), then correct with `effects` angle_zero and "
                   "`params` angle_zero_deg=VALUE"),
}


def sensor_problem(prob, effect: str, alpha_rad=None) -> M.Problem:
    """The calibration problem with one sensor effect free (a last parameter).

    ``torque_gain``: the reading scaled, ``(1 + ε)·model(x)`` (the reference
    method; the ergometer's own gravity model goes through the same sensor).
    ``angle_zero``: the gravity method's limb weight at the true angle
    ``α_rec − δ`` (the ergometer's correction is off).

    Parameters
    ----------
    prob : Problem
    effect : {"torque_gain", "angle_zero"}
    alpha_rad : ndarray
        The recorded angles (``angle_zero``).

    Returns
    -------
    Problem
    """
    k = len(prob.names)
    if effect == "torque_gain":
        def values(y, idx=None):
            return (1.0 + y[k]) * prob.model_values(y[:k], idx)
        lo, hi = -0.5, 0.5
    else:
        a = np.asarray(alpha_rad, float)

        def values(y, idx=None):
            aa = a if idx is None else a[idx]
            return y[2] * M.unit_weight_reading(aa - y[k], y[0], y[1], "none")
        lo, hi = -math.radians(45.0), math.radians(45.0)
    obs = prob.observed

    def residual(y, idx=None, obs_=None):
        o = obs if obs_ is None else obs_
        return values(y, idx) - (o if idx is None else o[idx])

    x0 = np.append(prob.linear_start, 0.0)
    return M.Problem(prob.method, [*prob.names, SENSOR_EFFECTS[effect][0]], residual, values,
                     obs, x0, np.append(prob.lower, lo), np.append(prob.upper, hi), prob.unit)


def _sensor_fit(prob, effect, x, run, loss, f_scale, alpha_rad):
    """The fit with ``effect`` free from the offset fit's estimate: (y, cov) or None."""
    ext = sensor_problem(prob, effect, alpha_rad)
    starts = [np.append(x, 0.0)] + [np.append(s, 0.0) for s in prob.starts(4)]
    try:
        sol = M.solve(ext, starts, loss=loss, f_scale=f_scale)
        cov, _ = ess_covariance(ext.residual, sol.x, run, ext.lower, loss)
    except (FitError, np.linalg.LinAlgError, ValueError):
        return None
    return ext, sol.x, cov


def _widen(est, E2, sd_E2, phi2, sd_phi2) -> None:
    """Widen the (E, φ) intervals to cover the other fit's too; the covariance with them."""
    e_lo = min(est.E_interval[0], E2 - Z95 * sd_E2)
    e_hi = max(est.E_interval[1], E2 + Z95 * sd_E2)
    phi2 = est.phi_deg + float(M.wrap_deg(phi2 - est.phi_deg))
    p_lo = min(est.phi_interval_deg[0], phi2 - Z95 * sd_phi2)
    p_hi = max(est.phi_interval_deg[1], phi2 + Z95 * sd_phi2)
    half_e = max(est.E - e_lo, e_hi - est.E)
    half_p = max(est.phi_deg - p_lo, p_hi - est.phi_deg)
    sd = np.sqrt(np.clip(np.diag(est.cov), 1e-300, None))
    k = np.array([max(half_e / (Z95 * sd[0]), 1.0), max(half_p / (Z95 * sd[1]), 1.0)])
    est.cov = est.cov * np.outer(k, k)
    est.E_interval = (float(est.E - half_e), float(est.E + half_e))
    est.phi_interval_deg = (float(est.phi_deg - half_p), float(est.phi_deg + half_p))


def shape_checks(est, prob, x, run, *, loss="linear", f_scale=1.0, alpha_rad=None) -> None:
    """Look for sensor effects in the residual's shape; warn, record and widen (module notes).

    Appends to ``est.warnings``, records ``est.shape`` (per effect tried: its value,
    SD, z, the residual ratio, E and φ with it free, and whether it was found) and
    widens ``est.E_interval``, ``est.phi_interval_deg`` and ``est.cov`` when found.

    Parameters
    ----------
    est : OffsetEstimate
    prob : Problem
        The offset fit; ``x`` its solution, ``run`` the run index per sample.
    loss, f_scale
        As the offset fit.
    alpha_rad : ndarray
        The recorded angles of the samples used.
    """
    tried = {"reference": ["torque_gain"], "gravity": ["angle_zero"]}.get(est.method, [])
    rss0 = float(np.sum(prob.residual(x) ** 2))
    for effect in tried:
        out = _sensor_fit(prob, effect, x, run, loss, f_scale, alpha_rad)
        if out is None:
            continue
        ext, y, cov = out
        k = len(prob.names)
        sd = np.sqrt(np.clip(np.diag(cov), 0, None))
        z = abs(y[k]) / sd[k] if sd[k] > 0 else float("inf")
        ratio = float(np.sum(ext.residual(y) ** 2)) / rss0 if rss0 > 0 else 1.0
        rms2 = math.sqrt(float(np.mean(ext.residual(y) ** 2))) * (180 / math.pi
                                                                  if prob.unit == "deg" else 1)
        found = bool(z > SHAPE_Z)
        # named only when it brings the residual to the noise floor; else part of a misfit
        alone = bool(found and not rms2 > SHAPE_FLOOR * est.noise_floor)
        E2, phi2 = float(y[0]), float(M.wrap_deg(math.degrees(y[1])))
        rec = {"parameter": ext.names[k], "value": float(y[k]), "sd": float(sd[k]),
               "z": float(z), "rss_ratio": ratio, "E": E2, "phi_deg": phi2, "found": found,
               "explains_residual": alone, "residual_rms": rms2}
        if effect == "angle_zero":
            rec.update(value=math.degrees(y[k]), sd=math.degrees(sd[k]))
        est.shape[effect] = rec
        sd_E2, sd_phi2 = float(sd[0]), math.degrees(float(sd[1]))
        if found:
            _shape_warning(est, effect, rec, cov)
            _widen(est, E2, sd_E2, phi2, sd_phi2)
        elif (sd_E2 > SHAPE_WIDER * math.sqrt(est.cov[0, 0])
              or sd_phi2 > SHAPE_WIDER * math.sqrt(est.cov[1, 1])):
            est.notes.append(_hidden_note(effect, rec, sd_E2, sd_phi2))


def _hidden_note(effect, rec, sd_E2, sd_phi2) -> Message:
    """A sensor effect these runs cannot see, though it would move E and φ.

    Returns
    -------
    Message
        A note; its value the effect's bound (a gain error as a fraction, an angle
        zero error in rad).
    """
    s = rec["sd"]
    rest = (f" would not show in these runs and would widen E to ±{100 * Z95 * sd_E2:.2f} "
            f"% points and φ to ±{Z95 * sd_phi2:.0f}°; the intervals assume none. A run that "
            f"measures it: {SENSOR_EFFECTS[effect][1]}")
    if effect == "torque_gain":
        return note("calibrate.torque_gain_unseen",
                    f"a torque-sensor gain error of up to ±{200 * s:.1f} %{rest}", value=2 * s)
    return note("calibrate.angle_zero_unseen",
                f"an angle-encoder zero error of up to ±{2 * s:.1f}°{rest}",
                value=math.radians(2 * s))


def _shape_warning(est, effect, rec, cov) -> None:
    """The warning of a sensor effect found in the residual's shape."""
    if not rec["explains_residual"]:
        est.warnings.append(warning(
            "calibrate.residual_structure",
            f"the residual has structure the offset model cannot make, and a sensor effect "
            f"({effect}) explains only part of it (with it free the residual RMS is "
            f"{rec['residual_rms']:.3g}, {rec['residual_rms'] / est.noise_floor:.1f}× the noise "
            f"floor; E = {100 * rec['E']:.2f} %, φ = {rec['phi_deg']:.1f}°): the intervals of E "
            f"and φ are widened to cover both fits; {misfit_hint(est.method)}",
            value=rec["residual_rms"]))
        return
    corr = float(cov[0, -1] / math.sqrt(cov[0, 0] * cov[-1, -1])) if cov[0, 0] > 0 else 0.0
    v, s = rec["value"], rec["sd"]
    what = (f"a torque-sensor gain error (torque_gain: the reading × {1 + v:.3f}, "
            f"ε = {100 * v:+.1f} % ± {100 * s:.1f} %)" if effect == "torque_gain" else
            f"an angle-encoder zero error (angle_zero: δ = {v:+.1f}° ± {s:.1f}°)")
    tied = (f" (these runs cannot tell it from E: correlation {corr:+.2f})"
            if abs(corr) > 0.95 else "")
    text = (f"the residual has the shape of {what}, which the offset model cannot make: with "
            f"it free the fit gives E = {100 * rec['E']:.2f} %, φ = {rec['phi_deg']:.1f}° "
            f"(against E = {100 * est.E:.2f} %, φ = {est.phi_deg:.1f}° without it) and leaves "
            f"{100 * rec['rss_ratio']:.0f} % of the residual; the intervals of E and φ are "
            f"widened to cover both{tied}")
    run = f". A run that measures it apart from E and φ: {SENSOR_EFFECTS[effect][1]}"
    if effect == "torque_gain":
        est.warnings.append(warning(
            "calibrate.torque_gain_found",
            f"{text}; at a single torque level a strap or another term that follows the angle "
            "looks the same (a gain scales with the torque: holds at two or more torque "
            f"levels tell them apart){run}", value=v))
    else:
        est.warnings.append(warning("calibrate.angle_zero_found", f"{text}{run}",
                                    value=math.radians(v)))
