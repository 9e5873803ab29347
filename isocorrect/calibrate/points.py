"""The offset from three points: the ergometer axis, the pad and the joint centre.

Each photo (or motion-capture frame) gives the three points in image
coordinates (x right, y *down*), in pixels or a length unit. The closed form
maps them into the model frame (x the direction the subject faces, y up,
counter-clockwise angles) and returns the offset vector v = (O_m − O_e)/l_e,
so that E = |v| and φ = atan2(v_y, v_x); its covariance follows from the
exact Jacobian and the point precision. Several photos are pooled per
condition (rest, effort). The page written by ``isocorrect calibrate-photo``
runs the same formula in JavaScript (``photo_page/points.js``); a test checks
the two agree. Documented in ``docs/photo-calibration.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from isocorrect.calibrate.photo_checks import result_checks
from isocorrect.calibrate.schema import METHODS, Calibration
from isocorrect.fit.covariance import Z95
from isocorrect.errors import ParameterError
from isocorrect.messages import Message, problem, warning

#: The calibration file's ``method`` (``manual`` until the schema knows ``points``).
FILE_METHOD = "points" if "points" in METHODS else "manual"
SIDES = ("right", "left")
CONDITIONS = ("rest", "effort")
JOINTS = ("knee", "ankle", "elbow", "shoulder")
#: Metres per unit of the point coordinates (``px``: scaled by the arm length).
UNITS_M = {"px": None, "mm": 1e-3, "cm": 1e-2, "m": 1.0}
#: 95 % quantile of χ² with 2 degrees of freedom, and its square root (the radius of the
#: 95 % disc of an isotropic 2-D normal, in SDs).
CHI2_2_95 = -2.0 * math.log(0.05)
R95_2D = math.sqrt(CHI2_2_95)
#: One click is good to about two screen pixels on a photo shown 1000 px wide.
CLICK_SCREEN_PX = 2.0
DISPLAY_PX = 1000.0
#: Where a photo's arm angle and the stated one may differ before a warning, deg.
ALPHA_CHECK_DEG = 5.0


def default_precision_px(width_px: float, height_px: float) -> float:
    """Default click precision (1 SD of each coordinate, image pixels) from the image size.

    Parameters
    ----------
    width_px, height_px : float
        Image size, pixels.

    Returns
    -------
    float
        ``max(0.5, 2 · max(width, height) / 1000)``: two screen pixels of the photo
        shown 1000 px wide.
    """
    return max(0.5, CLICK_SCREEN_PX * max(width_px, height_px) / DISPLAY_PX)


@dataclass
class PhotoPoints:
    """The points clicked on one photo and how to read them.

    Attributes
    ----------
    name : str
    axis, pad, joint : (float, float)
        Image coordinates (x right, y down) of the ergometer axis O_e, the pad P
        (where the arm length l_e is measured to) and the joint centre O_m.
    level : ((float, float), (float, float)) or None
        Two points on a horizontal line of the scene (a level reference).
    alpha_deg : float or None
        The arm angle in the model frame, when known (from an export or given).
    alpha_sd_deg : float
        Its standard uncertainty, deg.
    alpha_source : str
        ``given``, ``export``; set to ``level`` or ``image`` when α comes from the photo.
    side : str
        ``right`` (lateral photo of a right limb: the subject faces the image's right)
        or ``left`` (the image is the mirror of the model frame).
    condition : str
        ``rest`` or ``effort``.
    precision : float
        1 SD of each coordinate of each point, in ``unit``.
    unit : str
        ``px``, ``mm``, ``cm`` or ``m``.
    joint_name : str
        ``knee``, ``ankle``, ``elbow`` or ``shoulder`` (informative).
    export_side : str or None
        The side the export states, for the check.
    """

    name: str
    axis: tuple[float, float]
    pad: tuple[float, float]
    joint: tuple[float, float]
    precision: float
    level: tuple[tuple[float, float], tuple[float, float]] | None = None
    alpha_deg: float | None = None
    alpha_sd_deg: float = 0.0
    alpha_source: str = "given"
    side: str = "right"
    condition: str = "rest"
    unit: str = "px"
    joint_name: str = "knee"
    export_side: str | None = None

    def __post_init__(self):
        for key, allowed in (("side", SIDES), ("condition", CONDITIONS), ("unit", UNITS_M),
                             ("joint_name", JOINTS)):
            value = str(getattr(self, key)).lower()
            if value not in allowed:
                raise ParameterError(f"{self.name}: {key} = {value!r}: expected one of "
                                     f"{', '.join(allowed)}", param=key, value=value)
            setattr(self, key, value)
        if not (math.isfinite(self.precision) and self.precision > 0):
            raise ParameterError(f"{self.name}: precision = {self.precision!r} must be a "
                                 "positive number", param="precision", value=self.precision)
        if self.alpha_deg is None:
            self.alpha_source = "level" if self.level is not None else "image"

    @property
    def mode(self) -> str:
        """Where the frame's rotation comes from: ``alpha``, ``level`` or ``image``."""
        if self.alpha_deg is not None:
            return "alpha"
        return "level" if self.level is not None else "image"

    def vector(self) -> np.ndarray:
        """z = (axis, pad, joint, level 1, level 2, α rad): 11 numbers (unused ones 0)."""
        lv = self.level or ((0.0, 0.0), (0.0, 0.0))
        return np.array([*self.axis, *self.pad, *self.joint, *lv[0], *lv[1],
                         math.radians(self.alpha_deg or 0.0)], dtype=float)

    def variances(self) -> np.ndarray:
        """Variance of each entry of :meth:`vector` (unused entries 0)."""
        var = np.zeros(11)
        var[:6] = self.precision ** 2
        if self.mode == "level":
            var[6:10] = self.precision ** 2
        if self.mode == "alpha":
            var[10] = math.radians(self.alpha_sd_deg) ** 2
        return var


def _theta(v, s: float) -> float:
    """Angle of image vector v in the y-up frame mirrored by s (+1 right, −1 left)."""
    return math.atan2(-v[1], s * v[0])


def _dtheta(v, s: float) -> np.ndarray:
    """Gradient of :func:`_theta` with respect to v."""
    r2 = v[0] ** 2 + v[1] ** 2
    return s * np.array([v[1], -v[0]]) / r2


def _fold(lam: float) -> float:
    """A line's direction folded to (−π/2, π/2] (a line has no sense)."""
    while lam > math.pi / 2:
        lam -= math.pi
    while lam <= -math.pi / 2:
        lam += math.pi
    return lam


def offset_vector(z: np.ndarray, mode: str, sign: float,
                  scale: float | None) -> tuple[np.ndarray, np.ndarray]:
    """The closed form: offset vector v = (O_m − O_e)/l_e and arm angle α, with the Jacobian.

    Parameters
    ----------
    z : ndarray, shape (11,)
        :meth:`PhotoPoints.vector`: axis, pad, joint, level 1, level 2 (image x, y; y
        down) and α (rad, model frame; used in mode ``alpha``).
    mode : str
        ``alpha`` (the frame's rotation from α and the arm direction), ``level`` (from
        the level line) or ``image`` (the image's own horizontal).
    sign : float
        +1 (the subject faces the image's right) or −1 (mirrored).
    scale : float or None
        None: coordinates in pixels, v = (O_m − O_e)/|P − O_e|. Else metres per unit
        over l_e: v = (O_m − O_e)·scale.

    Returns
    -------
    out : ndarray, shape (3,)
        (v_x, v_y, α rad) in the model frame.
    jac : ndarray, shape (3, 11)
        ∂out/∂z.

    Raises
    ------
    ParameterError
        The pad is on the axis, or the level points coincide.
    """
    m, p = z[4:6] - z[0:2], z[2:4] - z[0:2]
    pp = float(p @ p)
    if pp == 0.0:
        raise ParameterError("the pad point is on the axis point: the arm has no length")
    drho = np.zeros(11)
    th_p, g_p = _theta(p, sign), _dtheta(p, sign)
    if mode == "alpha":
        rho = z[10] - th_p
        drho[2:4], drho[0:2], drho[10] = -g_p, g_p, 1.0
    elif mode == "level":
        ell = z[8:10] - z[6:8]
        if not ell @ ell > 0:
            raise ParameterError("the two level points coincide")
        rho = -_fold(_theta(ell, sign))
        g_l = _dtheta(ell, sign)
        drho[8:10], drho[6:8] = -g_l, g_l
    elif mode == "image":
        rho = 0.0
    else:
        raise ParameterError(f"unknown mode {mode!r}")
    k = 1.0 / math.sqrt(pp) if scale is None else float(scale)
    c, s = math.cos(rho), math.sin(rho)
    rot = np.array([[c, -s], [s, c]])
    dvdm = k * rot @ np.diag([sign, -1.0])
    v = dvdm @ m
    jac = np.zeros((3, 11))
    jac[0:2, 4:6] = dvdm
    jac[0:2, 0:2] -= dvdm
    if scale is None:  # v ∝ 1/|P − O_e|
        dk = -np.outer(v, p) / pp
        jac[0:2, 2:4] += dk
        jac[0:2, 0:2] -= dk
    jac[0:2, :] += np.outer([-v[1], v[0]], drho)
    alpha = th_p + rho
    jac[2, :] = drho
    jac[2, 2:4] += g_p
    jac[2, 0:2] -= g_p
    return np.array([v[0], v[1], alpha]), jac


@dataclass
class Offset:
    """An offset vector v = d/l_e (model frame) with its covariance, and what follows.

    Attributes
    ----------
    v : ndarray, shape (2,)
    cov_v : ndarray, shape (2, 2)
    arm_length_m : float
    """

    v: np.ndarray
    cov_v: np.ndarray
    arm_length_m: float

    @property
    def E(self) -> float:
        return float(math.hypot(*self.v))

    @property
    def phi_deg(self) -> float:
        return float(math.degrees(math.atan2(self.v[1], self.v[0])))

    @property
    def d_cm(self) -> float:
        return self.E * self.arm_length_m * 100.0

    @property
    def near_zero(self) -> bool:
        """The joint centre is on the axis within the point precision (95 % ellipse)."""
        if self.E == 0.0:
            return True
        try:
            q = float(self.v @ np.linalg.solve(self.cov_v, self.v))
        except np.linalg.LinAlgError:
            return False
        return q < CHI2_2_95

    @property
    def cov(self) -> np.ndarray:
        """Covariance of (E, phi_deg) by the Jacobian of (|v|, atan2 v)."""
        E = self.E
        if E == 0.0:
            return np.array([[float(np.max(np.linalg.eigvalsh(self.cov_v))), 0.0],
                             [0.0, (180.0 / math.sqrt(3.0)) ** 2]])
        vx, vy = self.v
        g = np.array([[vx / E, vy / E], [-vy / E ** 2 * 180 / math.pi, vx / E ** 2 * 180 / math.pi]])
        return g @ self.cov_v @ g.T

    def intervals(self) -> dict[str, list[float]]:
        """95 % bounds of E, φ (deg) and d (cm); E ≈ 0 gives E in [0, hi] and φ anything."""
        cov = self.cov
        if self.near_zero:
            hi = self.E + R95_2D * math.sqrt(max(float(np.max(np.linalg.eigvalsh(self.cov_v))), 0))
            e_int, p_int = [0.0, hi], [-180.0, 180.0]
        else:
            se_e, se_p = math.sqrt(max(cov[0, 0], 0)), math.sqrt(max(cov[1, 1], 0))
            e_int = [max(0.0, self.E - Z95 * se_e), self.E + Z95 * se_e]
            p_int = [self.phi_deg - Z95 * se_p, self.phi_deg + Z95 * se_p]
        return {"E": e_int, "phi_deg": p_int,
                "d_cm": [e * self.arm_length_m * 100 for e in e_int]}

    @property
    def correlation(self) -> float:
        c = self.cov
        den = math.sqrt(max(c[0, 0] * c[1, 1], 0.0))
        return float(c[0, 1] / den) if den > 0 else 0.0


@dataclass
class PhotoOffset(Offset):
    """One photo's offset: :class:`Offset` plus the arm angle and the photo's checks."""

    name: str = ""
    condition: str = "rest"
    alpha_deg: float = float("nan")
    alpha_se_deg: float = 0.0
    alpha_source: str = "image"
    precision: float = float("nan")
    unit: str = "px"
    warnings: list[Message] = field(default_factory=list)
    problems: list[Message] = field(default_factory=list)


def photo_offset(pts: PhotoPoints, arm_length_m: float) -> PhotoOffset:
    """The offset of one photo, with its covariance and checks.

    Parameters
    ----------
    pts : PhotoPoints
    arm_length_m : float
        l_e, m: scales pixels to d = E · l_e; for a length unit, E = d / l_e.

    Returns
    -------
    PhotoOffset

    Raises
    ------
    ParameterError
        Coincident points, or a non-positive arm length.
    """
    if not (math.isfinite(arm_length_m) and arm_length_m > 0):
        raise ParameterError(f"arm length {arm_length_m!r} m must be positive",
                             param="arm_length_m", value=arm_length_m)
    sign = 1.0 if pts.side == "right" else -1.0
    unit_m = UNITS_M[pts.unit]
    scale = None if unit_m is None else unit_m / arm_length_m
    z = pts.vector()
    out, jac = offset_vector(z, pts.mode, sign, scale)
    cov3 = jac @ np.diag(pts.variances()) @ jac.T
    res = PhotoOffset(v=out[:2], cov_v=cov3[:2, :2], arm_length_m=arm_length_m,
                      name=pts.name, condition=pts.condition,
                      alpha_deg=math.degrees(out[2]),
                      alpha_se_deg=math.degrees(math.sqrt(max(cov3[2, 2], 0.0))),
                      alpha_source=pts.alpha_source, precision=pts.precision, unit=pts.unit)
    _photo_checks(pts, z, sign, scale, arm_length_m, res)
    return res


def _photo_checks(pts, z, sign, scale, arm_length_m, res) -> None:
    """The side stated by the export, the arm's direction, the arm length in a length unit."""
    name = f"{pts.name}: "
    if pts.export_side and pts.export_side.lower() in SIDES and pts.export_side.lower() != pts.side:
        res.problems.append(problem(
            "photo.side_mismatch", f"the export states the {pts.export_side.lower()} side but "
            f"the points are read as side = {pts.side} (a lateral photo of the other limb is "
            "mirrored): set the side", value=pts.export_side.lower()).prefixed(name))
    if pts.mode == "alpha":
        for mode in (("level",) if pts.level is not None else ()) + ("image",):
            seen = math.degrees(offset_vector(z, mode, sign, scale)[0][2])
            other = math.degrees(offset_vector(z, mode, -sign, scale)[0][2])
            off = abs((seen - pts.alpha_deg + 180) % 360 - 180)
            off_m = abs((other - pts.alpha_deg + 180) % 360 - 180)
            ref = "the level reference" if mode == "level" else "the image's horizontal"
            if off > 4 * ALPHA_CHECK_DEG and off_m < ALPHA_CHECK_DEG:
                res.warnings.append(warning(
                    "photo.mirrored", f"the arm points as if the photo were mirrored (α "
                    f"{pts.alpha_deg:.1f}° stated, {seen:.1f}° against {ref} with side = "
                    f"{pts.side}): is it the other side?", value=math.radians(seen)).prefixed(name))
            elif mode == "level" and off > ALPHA_CHECK_DEG:
                res.warnings.append(warning(
                    "photo.alpha_against_level", f"the arm is at {seen:.1f}° against the level "
                    f"reference but α = {pts.alpha_deg:.1f}° is stated: check the time, the "
                    "angle frame or the level points", value=math.radians(seen)).prefixed(name))
    if scale is not None:
        arm = math.hypot(z[2] - z[0], z[3] - z[1]) * scale * arm_length_m
        tol = max(0.01 * arm_length_m, 3 * pts.precision * UNITS_M[pts.unit])
        if abs(arm - arm_length_m) > tol:
            res.warnings.append(warning(
                "photo.arm_length_mismatch", f"the pad is {100 * arm:.1f} cm from the axis in "
                f"the points but the arm length is {100 * arm_length_m:.1f} cm",
                value=float(arm)).prefixed(name))


def chi2_sf_even(x: float, dof: int) -> float:
    """Survival function of χ² with an even number of degrees of freedom (closed form)."""
    if dof <= 0:
        return 1.0
    h, term, total = x / 2.0, 1.0, 1.0
    for i in range(1, dof // 2):
        term *= h / i
        total += term
    return float(math.exp(-h) * total)


@dataclass
class PooledOffset(Offset):
    """Photos of one condition pooled (inverse-covariance weighted mean of v).

    ``chi2``/``dof`` test that the photos agree within their precision; when they do not
    (p < 0.05) ``cov_v`` is widened by χ²/dof and ``widened`` is set.
    """

    condition: str = "rest"
    photos: list[PhotoOffset] = field(default_factory=list)
    chi2: float = 0.0
    dof: int = 0
    p_value: float = 1.0
    widened: bool = False

    @property
    def spread_cm(self) -> float:
        """Largest distance between two photos' joint centres, cm (relative to the axis)."""
        vs = [p.v for p in self.photos]
        best = 0.0
        for i in range(len(vs)):
            for j in range(i + 1, len(vs)):
                best = max(best, float(np.hypot(*(vs[i] - vs[j]))))
        return best * self.arm_length_m * 100.0


def pool(photos: Sequence[PhotoOffset]) -> PooledOffset:
    """Pool photos of one condition: v̄ = (Σ W)⁻¹ Σ W v, W = cov_v⁻¹.

    Parameters
    ----------
    photos : sequence of PhotoOffset
        At least one, all with the same arm length.

    Returns
    -------
    PooledOffset
    """
    ws = [np.linalg.inv(p.cov_v) for p in photos]
    info = np.sum(ws, axis=0)
    cov = np.linalg.inv(info)
    v = cov @ np.sum([w @ p.v for w, p in zip(ws, photos)], axis=0)
    chi2 = float(sum((p.v - v) @ w @ (p.v - v) for w, p in zip(ws, photos)))
    dof = 2 * (len(photos) - 1)
    pval = chi2_sf_even(chi2, dof)
    widened = dof > 0 and pval < 0.05
    if widened:
        cov = cov * (chi2 / dof)
    return PooledOffset(v=v, cov_v=cov, arm_length_m=photos[0].arm_length_m,
                        condition=photos[0].condition, photos=list(photos), chi2=chi2,
                        dof=dof, p_value=pval, widened=widened)


@dataclass
class PointsResult:
    """Photos pooled per condition, the one the calibration uses, and the checks.

    Attributes
    ----------
    groups : dict
        Condition → :class:`PooledOffset`.
    chosen : PooledOffset
        Effort photos when there are any (the offset that biases the torque is the
        one under load), else rest, unless a condition was asked for.
    problems, warnings : list of Message
        Problems stop the calibration file (unless forced), as for the other methods.
    """

    groups: dict[str, PooledOffset]
    chosen: PooledOffset
    problems: list[Message] = field(default_factory=list)
    warnings: list[Message] = field(default_factory=list)

    @property
    def identifiable(self) -> bool:
        return not self.problems

    def movement_cm(self) -> tuple[float, float] | None:
        """Effort − rest joint centre (model frame x, y), cm, when both were photographed."""
        if "rest" not in self.groups or "effort" not in self.groups:
            return None
        dv = (self.groups["effort"].v - self.groups["rest"].v) * self.chosen.arm_length_m * 100
        return float(dv[0]), float(dv[1])

    def to_calibration(self, provenance: dict[str, Any] | None = None) -> Calibration:
        """The :class:`~isocorrect.calibrate.schema.Calibration` to write."""
        o = self.chosen
        phi = math.radians(o.phi_deg)
        first = o.photos[0]
        fit = {"photos": len(o.photos), "condition": o.condition, "chi2": o.chi2,
               "dof": o.dof, "p_value": o.p_value, "widened": o.widened,
               "spread_cm": o.spread_cm, "correlation_E_phi": o.correlation,
               "E_near_zero": o.near_zero, "photo_names": [p.name for p in o.photos],
               "photo_E": [p.E for p in o.photos],
               "photo_phi_deg": [p.phi_deg for p in o.photos],
               "photo_alpha_deg": [p.alpha_deg for p in o.photos]}
        mv = self.movement_cm()
        if mv is not None:
            fit["movement_effort_minus_rest_cm"] = list(mv)
        fit["point_precision"] = first.precision
        fit["point_unit"] = first.unit
        return Calibration(
            E=o.E, phi_deg=o.phi_deg, cov=o.cov, arm_length_m=o.arm_length_m,
            angle_frame="model", method=FILE_METHOD,
            frame={"name": "model", "sign": 1.0, "zero_deg": 0.0},
            interval={"level": 0.95, "method": "point-precision", **o.intervals()},
            fit=fit,
            anatomy={"anterior_cm": o.d_cm * math.cos(phi), "superior_cm": o.d_cm * math.sin(phi),
                     "convention": "knee set-up: +x anterior (the direction the extended shank "
                     "points), +y superior"},
            identifiable=self.identifiable, warnings=[*self.problems, *self.warnings],
            provenance=provenance or {})


def calibrate_points(photos: Sequence[PhotoPoints], arm_length_m: float,
                     condition: str | None = None) -> PointsResult:
    """E and φ from the points of one or several photos, pooled per condition, with checks.

    Parameters
    ----------
    photos : sequence of PhotoPoints
    arm_length_m : float
        l_e, m.
    condition : {None, "rest", "effort"}
        The photos the calibration uses; None: effort when there are any, else rest.

    Returns
    -------
    PointsResult

    Raises
    ------
    ParameterError
        No photos, no photo of the asked condition, or degenerate points.
    """
    if not photos:
        raise ParameterError("no photos (points) given")
    results = [photo_offset(p, arm_length_m) for p in photos]
    groups = {c: pool([r for r in results if r.condition == c]) for c in CONDITIONS
              if any(r.condition == c for r in results)}
    if condition is None:
        condition = "effort" if "effort" in groups else "rest"
    if condition not in groups:
        raise ParameterError(f"no photo at {condition} (photos at: {', '.join(groups)})",
                             param="condition", value=condition)
    out = PointsResult(groups=groups, chosen=groups[condition])
    for r in results:
        out.problems.extend(r.problems)
        out.warnings.extend(r.warnings)
    result_checks(out)
    return out
