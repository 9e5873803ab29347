"""Describe a residual by the signatures effects leave (docs/catalogue.md).

The residual r (model − measured) is regressed on families of regressors,
each a modulating factor times a small angle basis
B(α) = [1, cos α, sin α, cos 2α, sin 2α]:

==================  =====================  =======================================
family              factor                 e.g.
==================  =====================  =======================================
``constant``        1                      residual gravity, strap stiffness
``torque``          C_m                    offset, a gain error
``torque_dir``      |C_m| · sgn(α̇)         Coulomb friction (con/ecc differ)
``speed``           α̇                      strap damping (sign of α̇, ∝ speed)
``speed2``          α̇²                     limb inertia at constant speed
``accel``           α̈                      limb inertia in the ramps
==================  =====================  =======================================

Which effects leave which family is each effect's ``signature``
(catalogue and plug-ins alike).

The *share* of a family is the drop in the residual sum of squares when it
is removed from the full regression (its unique contribution), divided by
the systematic part of the residual, RSS₀ − n σ² (σ: noise floor). A family
the run cannot separate (one torque level, one speed, one direction) is
reported as such instead of guessed.

The residual counts as at the noise floor with the same rule as compare and
diagnose (RMS ≤ ``REACH_FACTOR`` × noise floor,
:func:`isocorrect.diagnose.compare.at_noise_floor`); otherwise its
signature is always described.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from isocorrect.diagnose.noise import REACH_FACTOR, at_noise_floor
from isocorrect.physics.effects.base import SIGNATURE_FAMILIES
from isocorrect.physics.effects.registry import effects_with_signature

FAMILIES = SIGNATURE_FAMILIES

FAMILY_WORDS = {
    "constant": "the same at every torque level, speed and direction",
    "torque": "proportional to the torque level, the same in both directions",
    "torque_dir": "proportional to the torque level, opposite in concentric and eccentric work",
    "speed": "proportional to speed, its sign following the direction of motion",
    "speed2": "growing with the square of speed",
    "accel": "following the arm's acceleration (ramps)",
}


def _basis(alpha_rad: np.ndarray) -> np.ndarray:
    a = alpha_rad
    return np.column_stack([np.ones_like(a), np.cos(a), np.sin(a), np.cos(2 * a), np.sin(2 * a)])


def family_factors(run) -> dict[str, np.ndarray]:
    """The modulating factor of each family at the run's samples."""
    k = run.kin
    c = run.reference_nm if run.reference_nm is not None else np.zeros(len(run))
    return {
        "constant": np.ones(len(run)),
        "torque": c,
        "torque_dir": np.abs(c) * np.sign(k.alpha_dot_rad_s),
        "speed": k.alpha_dot_rad_s,
        "speed2": k.alpha_dot_rad_s ** 2,
        "accel": k.alpha_ddot_rad_s2,
    }


@dataclass
class Signature:
    """A residual described in docs/physics.md §3 terms."""

    systematic_rms_nm: float
    shares: dict[str, float]
    separable: dict[str, bool]
    grows_with_torque: bool | None
    depends_on_direction: bool | None
    grows_with_speed: bool | None
    angle_shape: str
    looks_like: list[str]
    words: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"systematic_rms_nm": self.systematic_rms_nm, "shares": self.shares,
                "separable": self.separable, "grows_with_torque": self.grows_with_torque,
                "depends_on_direction": self.depends_on_direction,
                "grows_with_speed": self.grows_with_speed, "angle_shape": self.angle_shape,
                "looks_like": self.looks_like, "words": self.words}


def _separability(run) -> dict[str, bool]:
    active = run.direction != "rest"
    levels = np.unique(np.round(run.torque_level_nm[active], 1))
    levels = levels[levels > 0]
    moving = run.motion != 0
    speeds = np.unique(np.round(run.speed_dps[moving & active], 0))
    dirs = set(np.unique(run.direction[moving]).tolist())
    still = np.count_nonzero(~moving & active) > 0
    return {
        "torque": levels.size >= 2 or (still and moving.any()),
        "direction": {"con", "ecc"} <= dirs,
        "speed": speeds.size >= 2 or (still and moving.any()),
    }


def describe_residual(run, residual_nm: np.ndarray, noise, effects=(),
                      structured: bool = False) -> Signature:
    """Regress the residual on the signature families and describe it in words.

    Parameters
    ----------
    run : Run
    residual_nm : ndarray
        Model − measured, N·m.
    noise : NoiseFloor
        Its SD sets what counts as systematic.
    effects : sequence of Effect, optional
        Plug-ins whose ``signature`` may name them too (the catalogue always does).
    structured : bool
        Describe the residual even at the noise floor (its size is the noise's,
        but a test found structure in it).

    Returns
    -------
    Signature
    """
    r = np.asarray(residual_nm, float)
    n = r.size
    cols = _family_columns(run)
    # subsample long runs: the regression needs shapes, not every sample
    idx = np.arange(0, n, max(1, n // 20000))
    shares, coef, systematic = _shares(r[idx], {k: v[idx] for k, v in cols.items()},
                                       idx.size * noise.sd_nm ** 2)
    names = list(cols)
    sep = _separability(run)
    sys_rms = math.sqrt(systematic / idx.size)
    rms = math.sqrt(float(np.dot(r, r)) / max(n, 1))
    small = at_noise_floor(rms, noise.sd_nm) and not structured
    words = []
    if structured and at_noise_floor(rms, noise.sd_nm):
        words.append(f"the residual is at the noise floor in size (RMS {rms:.2g} N·m against "
                     f"noise {noise.sd_nm:.2g} N·m, within {REACH_FACTOR:g}×) but not white: "
                     "structure is left")
    if small:
        words.append(f"the residual is at the noise floor (RMS {rms:.2g} N·m against noise "
                     f"{noise.sd_nm:.2g} N·m, within {REACH_FACTOR:g}×): nothing left to "
                     "describe")

    def verdict(val: float, separable: bool) -> bool | None:
        if small:
            return False
        return None if not separable else bool(val > SHARE_THRESHOLD)

    g_t = verdict(shares["torque"] + shares["torque_dir"], sep["torque"])
    g_d = verdict(shares["torque_dir"] + shares["speed"], sep["direction"])
    g_s = verdict(shares["speed"] + shares["speed2"] + shares["accel"], sep["speed"])
    # angle shape of the dominant family
    dominant = max(FAMILIES, key=lambda k: shares[k])
    shape = "flat"
    if not small and dominant in cols:
        j = names.index(dominant)
        shape = _shape_words(run, coef[5 * j: 5 * j + 5], dominant)
    looks: list = []
    if not small:
        looks = _looks_like(shares, effects)
        words.extend(_share_words(shares, sep, shape))
        words.insert(0, f"systematic part {sys_rms:.2g} N·m RMS on top of the noise "
                        f"{noise.sd_nm:.2g} N·m")
    return Signature(systematic_rms_nm=sys_rms, shares=shares, separable=sep,
                     grows_with_torque=g_t, depends_on_direction=g_d, grows_with_speed=g_s,
                     angle_shape=shape, looks_like=looks, words=words)


#: Share of the systematic residual above which a family counts as present.
SHARE_THRESHOLD = 0.15


def _family_columns(run) -> dict[str, np.ndarray]:
    """Each signature family's regressors: its factor (scaled to unit RMS) × the angle basis."""
    B = _basis(run.kin.alpha_rad)
    facs = family_factors(run)
    cols: dict[str, np.ndarray] = {}
    for name in FAMILIES:
        f = facs[name]
        scale = float(np.sqrt(np.mean(f ** 2)))
        if scale == 0 or not np.isfinite(scale):
            continue
        cols[name] = (f / scale)[:, None] * B
    return cols


def _shares(r: np.ndarray, cols: dict, floor: float):
    """(share of the systematic residual each family explains, the full fit's coefficients,
    the systematic sum of squares), from the drop in RSS when a family is left out.

    Every regression is solved in the triangular factor of one QR of all the
    columns (X = QR: the least squares of X_S c ≈ r is that of R_S c ≈ Qᵀr, plus
    the part of r outside X), with the rank cut of a least squares on X itself."""
    names = list(cols)
    rss0 = float(np.dot(r, r))
    if names:
        X = np.hstack([cols[c] for c in names])
        Q, R = np.linalg.qr(X)
        qr_ = Q.T @ r
        e_out = r - Q @ qr_
        outside = float(np.dot(e_out, e_out))
        where, at = {}, 0
        for c in names:
            where[c] = np.arange(at, at + cols[c].shape[1])
            at += cols[c].shape[1]
        rcond = np.finfo(float).eps * max(X.shape)

    def rss(subset):
        idx = np.concatenate([where[c] for c in subset])
        coef, *_ = np.linalg.lstsq(R[:, idx], qr_, rcond=rcond)
        e = qr_ - R[:, idx] @ coef
        return float(np.dot(e, e)) + outside, coef

    full, coef = rss(names) if names else (rss0, np.zeros(0))
    systematic = max(rss0 - floor, 0.0)
    shares: dict[str, float] = {}
    for name in names:
        rest = [c for c in names if c != name]
        drop = (rss(rest)[0] if rest else rss0) - full
        shares[name] = float(np.clip(drop / systematic, 0.0, 1.0)) if systematic > 0 else 0.0
    for name in FAMILIES:
        shares.setdefault(name, 0.0)
    return shares, coef, systematic


def _looks_like(shares: dict, effects) -> list:
    """The effects whose signature is a family above the threshold, strongest first."""
    looks: list = []
    for fam in sorted(FAMILIES, key=lambda k: -shares[k]):
        if shares[fam] > SHARE_THRESHOLD:
            for e in effects_with_signature(fam, effects):
                if e not in looks:
                    looks.append(e)
    return looks


def _share_words(shares: dict, sep: dict, shape: str) -> list[str]:
    """The signature in words: each family's share, what the run cannot separate, the shape."""
    words = [f"{shares[fam]:.0%} of the systematic residual is {FAMILY_WORDS[fam]}"
             for fam in sorted(FAMILIES, key=lambda k: -shares[k])
             if shares[fam] > SHARE_THRESHOLD]
    for key, label in (("torque", "torque level"), ("direction", "direction (con/ecc)"),
                       ("speed", "speed")):
        if not sep[key]:
            words.append(f"the run does not vary {label}: effects that differ only in "
                         f"their {label} dependence cannot be told apart")
    words.append(f"angle shape: {shape}")
    return words


def _shape_words(run, c5: np.ndarray, family: str) -> str:
    """Where the angle profile of a family peaks, where it changes sign, which harmonic."""
    a = run.kin.alpha_rad
    grid = np.linspace(float(np.min(a)), float(np.max(a)), 181)
    prof = _basis(grid) @ c5
    i = int(np.argmax(np.abs(prof)))
    sign_changes = np.flatnonzero(np.diff(np.sign(prof)) != 0)
    h1 = math.hypot(c5[1], c5[2])
    h2 = math.hypot(c5[3], c5[4])
    parts = [f"largest near {math.degrees(grid[i]):.0f}°"]
    if sign_changes.size:
        parts.append("changes sign near " + ", ".join(
            f"{math.degrees(grid[k]):.0f}°" for k in sign_changes[:3]))
    else:
        parts.append("one sign over the range")
    if h2 > 1.5 * h1:
        parts.append("mostly a 2α harmonic (like E cos(φ − 2α))")
    elif h1 > 1.5 * h2:
        parts.append("mostly a 1α harmonic")
    return ", ".join(parts)


__all__ = ["describe_residual", "Signature", "FAMILIES", "family_factors"]
