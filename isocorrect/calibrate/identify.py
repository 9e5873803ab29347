"""Can these runs pin E and φ? Checks, each with the run that would fix it.

A *problem* means the run cannot support the number (the command line then
writes nothing and exits 1 unless ``--force``); a *warning* means the number
stands but something is worth knowing. Each is a :class:`~isocorrect.messages.Message`
with a ``calibrate.*`` code (docs/messages.md).

=============================  ============================================  =========
check                          rule                                          kind
=============================  ============================================  =========
range of motion                < 20° (gravity: < 45°)                        problem
                               < 60° (gravity: < 80°, after the ramps are   warning
                               left out of a 90° sweep)
hold angles (isometric runs)   < 3 distinct angles                           problem
                               < 5 distinct angles                           warning
E and φ entangled              |corr(E, φ)| > 0.95 (E clearly above 0)       problem
precision                      95 % half-width of E > 0.02                   problem
                               (named "torque small against noise" when the
                               median |C_ref| is < 20 × the noise floor)
direction                      95 % half-width of φ > 30° with E clearly > 0  problem
offset indistinguishable       E interval reaches 0 (φ then means nothing)   warning
plausibility                   E > 0.25                                      warning
misfit                         residual RMS > 2 × noise floor (not for       warning
                               noise-free data)
=============================  ============================================  =========
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.physics.effects.gravity import Gravity
from isocorrect.physics.effects.offset import Offset
from isocorrect.messages import Message, problem, warning

RANGE_PROBLEM_DEG = {"reference": 20.0, "limb-angle": 20.0, "gravity": 45.0}
RANGE_WARN_DEG = {"reference": 60.0, "limb-angle": 60.0, "gravity": 80.0}
#: A noise floor below this (in the residual's unit) means numerically noise-free data:
#: a ratio against it says nothing.
NOISE_FREE = 1e-9
MAX_CORR = 0.95
MAX_E_HALF = 0.02
MAX_PHI_HALF_DEG = 30.0
FIX_HOLDS = "record holds at ≥ 5 angles spread over ≥ 60°"


def hold_angles_deg(alpha_rad: np.ndarray, moving: np.ndarray, gap_deg: float = 2.0) -> np.ndarray:
    """Distinct hold angles: still samples' angles clustered with gaps > ``gap_deg``."""
    still = np.sort(np.degrees(alpha_rad[~moving]))
    if still.size == 0:
        return still
    breaks = np.flatnonzero(np.diff(still) > gap_deg)
    groups = np.split(still, breaks + 1)
    # ignore tiny clusters (a few samples passing through)
    return np.array([float(np.median(g)) for g in groups if g.size >= 5])


def check(est, reference_nm, alpha_rad, moving) -> tuple[list[Message], list[Message]]:
    """Identifiability problems and warnings of an :class:`OffsetEstimate`.

    Parameters
    ----------
    est : OffsetEstimate
    reference_nm : ndarray or None
        The reference torques of the samples used (reference method), N·m.
    alpha_rad, moving : ndarray
        The arm angle of each sample used, and whether it is inside a sweep.

    Returns
    -------
    problems, warnings : list of Message
    """
    problems: list[Message] = []
    warnings: list[Message] = []
    m = est.method
    fix_range = _coverage_checks(m, alpha_rad, moving, problems, warnings)
    _precision_checks(est, reference_nm, fix_range, problems)
    e_clear = est.E_interval[0] > 0
    if not e_clear and not problems:
        warnings.append(warning(
            "calibrate.offset_indistinguishable_from_zero",
            f"the offset is indistinguishable from zero (E < {est.E_interval[1]:.4f}, "
            f"d < {est.d_interval_cm[1]:.2f} cm): φ means nothing here",
            value=float(est.E_interval[1])))
    if est.E > 0.25:
        warnings.append(warning(
            "calibrate.implausible_e",
            f"E = {est.E:.3f} is outside the plausible 0–0.25 (d = {est.d_cm:.1f} cm): "
            "check the arm length, the reference scaling and the angle frame",
            value=float(est.E)))
    if (est.noise_floor > NOISE_FREE and math.isfinite(est.noise_floor)
            and est.residual_rms > 2 * est.noise_floor):
        warnings.append(warning(
            "calibrate.misfit",
            f"residual RMS {est.residual_rms:.3g} {est.residual_unit} is "
            f"{est.residual_rms / est.noise_floor:.1f}× the noise floor "
            f"({est.noise_floor:.3g}): the offset model does not explain all of the "
            f"run; {misfit_hint(m)}",
            value=residual_si(est.residual_rms, est.residual_unit)))
    return problems, warnings


def _coverage_checks(m, alpha_rad, moving, problems, warnings) -> str:
    """The range of motion and the hold angles: onto ``problems`` and ``warnings``.

    Returns
    -------
    str
        The run that would fix a poorly pinned offset, in words.
    """
    lo_deg, hi_deg = np.degrees(np.percentile(alpha_rad, [0.5, 99.5]))
    span = float(hi_deg - lo_deg)
    if m == "gravity":
        fix_range = "record a slow passive sweep over ≥ 90° (e.g. −90° to 0°, hanging to extended)"
    else:
        fix_range = FIX_HOLDS if not moving.mean() > 0.5 else "sweep over ≥ 60°"
    if span < RANGE_PROBLEM_DEG[m]:
        problems.append(problem(
            "calibrate.range_too_small",
            f"range of motion too small ({span:.0f}° from {lo_deg:.0f}° to "
            f"{hi_deg:.0f}°): E and φ cannot be told apart; {fix_range}",
            value=math.radians(span)))
    elif span < RANGE_WARN_DEG[m]:
        warnings.append(warning(
            "calibrate.narrow_range",
            f"narrow range of motion ({span:.0f}°): {fix_range} for tighter bounds",
            value=math.radians(span)))
    if moving.mean() < 0.5 and m != "gravity":
        holds = hold_angles_deg(alpha_rad, moving)
        if holds.size < 3:
            which = ("one angle only" if holds.size <= 1 else
                     f"only {holds.size} hold angles ({', '.join(f'{h:.0f}°' for h in holds)})")
            problems.append(problem(
                "calibrate.too_few_holds",
                f"{which}: too few angles to pin E and φ and check the fit; {FIX_HOLDS}",
                value=int(holds.size)))
        elif holds.size < 5:
            warnings.append(warning(
                "calibrate.few_holds",
                f"only {holds.size} hold angles; {FIX_HOLDS} for a checked fit",
                value=int(holds.size)))
    return fix_range


def _precision_checks(est, reference_nm, fix_range, problems) -> None:
    """How well E and φ are pinned, and whether they are entangled: onto ``problems``."""
    e_half = 0.5 * (est.E_interval[1] - est.E_interval[0])
    phi_half = 0.5 * (est.phi_interval_deg[1] - est.phi_interval_deg[0])
    e_clear = est.E_interval[0] > 0
    if e_half > MAX_E_HALF or not math.isfinite(e_half):
        if reference_nm is not None and est.noise_floor > 0:
            med = float(np.median(np.abs(reference_nm)))
            snr = med / est.noise_floor
        else:
            med, snr = float("nan"), float("inf")
        if snr < 20:
            problems.append(problem(
                "calibrate.torque_small_against_noise",
                f"torque small against noise (median reference {med:.2g} N·m, noise floor "
                f"{est.noise_floor:.2g} N·m): E is only known to ±{e_half:.3f}; record at a "
                f"reference torque ≥ {20 * est.noise_floor:.2g} N·m (20 × noise) or longer holds",
                value=med))
        else:
            problems.append(problem(
                "calibrate.e_imprecise",
                f"E is only known to ±{e_half:.3f} (limit ±{MAX_E_HALF}): the run "
                f"does not pin the offset; {fix_range}, and more or longer holds",
                value=e_half))
    if e_clear and abs(est.correlation) > MAX_CORR:
        problems.append(problem(
            "calibrate.e_phi_entangled",
            f"E and φ are entangled (correlation {est.correlation:+.3f}): the run "
            f"only fixes a combination of them; {fix_range}",
            value=float(est.correlation)))
    if e_clear and phi_half > MAX_PHI_HALF_DEG:
        problems.append(problem("calibrate.phi_imprecise",
                                f"φ is only known to ±{phi_half:.0f}°: {fix_range}",
                                value=math.radians(phi_half)))


def residual_si(value: float, unit: str) -> float:
    """A residual in SI: N·m as it is, degrees (the limb-angle method) in radians."""
    return math.radians(value) if unit == "deg" else float(value)


def misfit_hint(method: str) -> str:
    """What to do about a misfit, with a command that can run on such a run.

    ``compare`` and ``diagnose`` need a reference torque or a limb angle, so a
    gravity-method run (neither) gets the residual plot and ``inspect``.
    """
    if method == "gravity":
        return ("the gravity method needs a slow passive sweep with the ergometer's gravity "
                "correction off, and this run has more in it (active torque, friction, a "
                "table already removed?): 'isocorrect inspect FILE' shows its gravity state "
                "and movements, and estimate-offset with `plot` residual.png (and `force` "
                "when the run cannot pin E and φ) draws the residual by angle")
    return ("strap, friction, the limb's weight, a moving joint centre? 'isocorrect diagnose "
            "FILE' ranks the missing effects; 'isocorrect compare FILE' shows the fit by angle")


def plausibility_warnings(arm_length_m: float, limb_mass_kg: float | None = None,
                          limb_com_m: float | None = None) -> list[Message]:
    """Warnings for values outside the catalogue's plausible ranges (keywords, units).

    The ranges are those of the ``arm_length_m`` (:mod:`isocorrect.physics.effects.offset`),
    ``limb_mass_kg`` and ``limb_com_m`` (:mod:`isocorrect.physics.effects.gravity`) parameters.
    """
    def plaus(effect, name):
        return next(p.plausible for p in effect.parameters if p.name == name)

    out = []
    checks = [("arm_length_m", "arm length", "cm", 100.0, arm_length_m,
               plaus(Offset, "arm_length_m"),
               "the axis-to-pad distance: d = E·l_e and the strap and friction terms use it")]
    if limb_mass_kg is not None:
        checks.append(("limb_mass_kg", "limb mass", "kg", 1.0, limb_mass_kg,
                       plaus(Gravity, "limb_mass_kg"), "the limb segment on the pad"))
    if limb_com_m is not None:
        checks.append(("limb_com_m", "limb centre of mass", "cm", 100.0, limb_com_m,
                       plaus(Gravity, "limb_com_m"), "joint centre to the limb's centre of mass"))
    for key, label, unit, k, v, (lo, hi), what in checks:
        if v is not None and math.isfinite(v) and not (lo <= v <= hi):
            out.append(warning("calibrate.implausible_value",
                               f"{label} {k * v:g} {unit} is outside the plausible {k * lo:g}–"
                               f"{k * hi:g} {unit} ({what}): check `{key}` and its unit",
                               value=float(v)))
    return out
