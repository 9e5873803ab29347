"""Can these runs pin E and φ? Checks, each with the run that would fix it.

A *problem* means the run cannot support the number (the command line then
writes nothing and exits 1 unless ``--force``); a *warning* means the number
stands but something is worth knowing.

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

from isocorrect.effects.gravity import Gravity
from isocorrect.effects.offset import Offset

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


def check(est, reference_nm, alpha_rad, moving) -> tuple[list[str], list[str]]:
    """Identifiability problems and warnings of an :class:`OffsetEstimate`."""
    problems: list[str] = []
    warnings: list[str] = []
    m = est.method
    lo_deg, hi_deg = np.degrees(np.percentile(alpha_rad, [0.5, 99.5]))
    span = float(hi_deg - lo_deg)
    if m == "gravity":
        fix_range = "record a slow passive sweep over ≥ 90° (e.g. −90° to 0°, hanging to extended)"
    else:
        fix_range = FIX_HOLDS if not moving.mean() > 0.5 else "sweep over ≥ 60°"
    if span < RANGE_PROBLEM_DEG[m]:
        problems.append(f"range of motion too small ({span:.0f}° from {lo_deg:.0f}° to "
                        f"{hi_deg:.0f}°): E and φ cannot be told apart; {fix_range}")
    elif span < RANGE_WARN_DEG[m]:
        warnings.append(f"narrow range of motion ({span:.0f}°): {fix_range} for tighter bounds")
    if moving.mean() < 0.5 and m != "gravity":
        holds = hold_angles_deg(alpha_rad, moving)
        if holds.size < 3:
            which = ("one angle only" if holds.size <= 1 else
                     f"only {holds.size} hold angles ({', '.join(f'{h:.0f}°' for h in holds)})")
            problems.append(f"{which}: too few angles to pin E and φ and check the fit; "
                            f"{FIX_HOLDS}")
        elif holds.size < 5:
            warnings.append(f"only {holds.size} hold angles; {FIX_HOLDS} for a checked fit")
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
            problems.append(
                f"torque small against noise (median reference {med:.2g} N·m, noise floor "
                f"{est.noise_floor:.2g} N·m): E is only known to ±{e_half:.3f}; record at a "
                f"reference torque ≥ {20 * est.noise_floor:.2g} N·m (20 × noise) or longer holds")
        else:
            problems.append(f"E is only known to ±{e_half:.3f} (limit ±{MAX_E_HALF}): the run "
                            f"does not pin the offset; {fix_range}, and more or longer holds")
    if e_clear and abs(est.correlation) > MAX_CORR:
        problems.append(f"E and φ are entangled (correlation {est.correlation:+.3f}): the run "
                        f"only fixes a combination of them; {fix_range}")
    if e_clear and phi_half > MAX_PHI_HALF_DEG:
        problems.append(f"φ is only known to ±{phi_half:.0f}°: {fix_range}")
    if not e_clear and not problems:
        warnings.append(f"the offset is indistinguishable from zero (E < {est.E_interval[1]:.4f}, "
                        f"d < {est.d_interval_cm[1]:.2f} cm): φ means nothing here")
    if est.E > 0.25:
        warnings.append(f"E = {est.E:.3f} is outside the plausible 0–0.25 (d = {est.d_cm:.1f} cm): "
                        "check the arm length, the reference scaling and the angle frame")
    if (est.noise_floor > NOISE_FREE and math.isfinite(est.noise_floor)
            and est.residual_rms > 2 * est.noise_floor):
        warnings.append(f"residual RMS {est.residual_rms:.3g} {est.residual_unit} is "
                        f"{est.residual_rms / est.noise_floor:.1f}× the noise floor "
                        f"({est.noise_floor:.3g}): the offset model does not explain all of the "
                        f"run; {misfit_hint(m)}")
    return problems, warnings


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
                          limb_com_m: float | None = None) -> list[str]:
    """Warnings for values outside the catalogue's plausible ranges (keywords, units).

    The ranges are those of the ``arm_length_m`` (:mod:`isocorrect.effects.offset`),
    ``limb_mass_kg`` and ``limb_com_m`` (:mod:`isocorrect.effects.gravity`) parameters.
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
            out.append(f"{label} {k * v:g} {unit} is outside the plausible {k * lo:g}–"
                       f"{k * hi:g} {unit} ({what}): check `{key}` and its unit")
    return out
