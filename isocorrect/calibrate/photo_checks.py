"""The checks of a photo calibration's pooled offset (:func:`result_checks`).

The photos of each condition pooled, the offset the calibration uses is checked as the
other methods' are: how well E and φ are pinned (a problem stops the calibration file),
whether the photos agree, whether the joint centre moves under load, and whether E is
plausible. Documented in ``docs/photo-calibration.md``.
"""

from __future__ import annotations

import math

from isocorrect.calibrate.identify import MAX_CORR, MAX_E_HALF, MAX_PHI_HALF_DEG
from isocorrect.messages import problem, warning


def result_checks(out) -> None:
    """Identifiability and plausibility of the chosen offset, and the spread of the photos.

    Parameters
    ----------
    out : PointsResult
        Its ``problems`` and ``warnings`` are appended to.
    """
    o = out.chosen
    iv = o.intervals()
    e_half = 0.5 * (iv["E"][1] - iv["E"][0])
    if o.condition == "rest" and "effort" not in out.groups:
        out.warnings.append(warning(
            "photo.rest_only", "photos at rest only: they show the alignment error; the offset "
            "during the contraction (what biases the torque) can be centimetres larger: add a "
            "photo at effort"))
    for cond, g in out.groups.items():
        if g.widened:
            out.warnings.append(warning(
                "photo.photos_disagree",
                f"the {cond} photos disagree by more than the point precision explains "
                f"(χ² = {g.chi2:.1f} on {g.dof} dof; joint centres up to {g.spread_cm:.1f} cm "
                f"apart): the joint centre moves over the range; bounds widened by "
                f"×{math.sqrt(g.chi2 / g.dof):.2f}", value=g.spread_cm / 100))
    mv = out.movement_cm()
    if mv is not None:
        out.warnings.append(warning(
            "photo.joint_moves_under_load", f"under load the joint centre moves "
            f"{math.hypot(*mv):.1f} cm (x {mv[0]:+.1f} cm, y {mv[1]:+.1f} cm) from where it is "
            "at rest", value=math.hypot(*mv) / 100))
    if e_half > MAX_E_HALF:
        out.problems.append(problem(
            "photo.e_imprecise", f"E is only known to ±{e_half:.3f} (limit ±{MAX_E_HALF}): "
            "click the points more precisely (zoom in), or photograph closer", value=e_half))
    if o.near_zero:
        out.warnings.append(warning(
            "photo.offset_indistinguishable_from_zero", f"the joint centre is on the axis "
            f"within the point precision: E ≈ 0 (E < {iv['E'][1]:.4f}, d < "
            f"{iv['d_cm'][1]:.2f} cm); φ means nothing here", value=float(iv["E"][1])))
    else:
        phi_half = 0.5 * (iv["phi_deg"][1] - iv["phi_deg"][0])
        if phi_half > MAX_PHI_HALF_DEG:
            out.problems.append(problem(
                "photo.phi_imprecise", f"φ is only known to ±{phi_half:.0f}°: click more "
                "precisely", value=math.radians(phi_half)))
        if abs(o.correlation) > MAX_CORR:
            out.problems.append(problem(
                "photo.e_phi_entangled", f"E and φ are entangled (correlation "
                f"{o.correlation:+.3f})", value=o.correlation))
    if o.E > 0.25:
        out.warnings.append(warning(
            "photo.implausible_e", f"E = {o.E:.3f} is outside the plausible 0–0.25 (d = "
            f"{o.d_cm:.1f} cm): check the arm length, the pad point and the joint centre",
            value=o.E))
