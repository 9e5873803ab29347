"""Unit conversions, in one place.

Inside isocorrect everything is SI: rad, rad/s, rad/s², s, N·m, m, kg.
Files and the command line speak degrees, centimetres, ft·lbf, ms and so on;
they convert here, at the edges, and nowhere else.
"""

from __future__ import annotations

import math

import numpy as np

G = 9.80665
"""Standard gravity, m/s²."""

FT_LBF_TO_NM = 1.3558179483314004
"""One foot-pound-force in newton-metres (exact by definition of lbf and ft)."""

DEG = math.pi / 180.0

#: Factors that take a value *to* SI, keyed by the canonical unit name.
TO_SI: dict[str, float] = {
    # torque
    "nm": 1.0,
    "ftlbf": FT_LBF_TO_NM,
    "dnm": 0.1,  # 0.1 N·m (IsoMed raw counts)
    # angle
    "rad": 1.0,
    "deg": DEG,
    "ddeg": 0.1 * DEG,  # 0.1 degree
    # angular velocity
    "rad/s": 1.0,
    "deg/s": DEG,
    "ddeg/s": 0.1 * DEG,
    # time
    "s": 1.0,
    "ms": 1e-3,
    # length
    "m": 1.0,
    "cm": 1e-2,
    "mm": 1e-3,
    # mass
    "kg": 1.0,
}

#: Spellings found in file headers and on the command line, mapped to canonical names.
ALIASES: dict[str, str] = {
    "n·m": "nm", "n.m": "nm", "n-m": "nm", "nm": "nm", "newton-meters": "nm",
    "newton-metres": "nm", "newtonmeters": "nm", "n m": "nm",
    "ft-lb": "ftlbf", "ftlb": "ftlbf", "ft·lbf": "ftlbf", "ft-lbf": "ftlbf",
    "foot-pounds": "ftlbf", "ft.lb": "ftlbf", "lbft": "ftlbf", "lb-ft": "ftlbf", "ftlbs": "ftlbf",
    "ft-lbs": "ftlbf",
    "deg": "deg", "degree": "deg", "degrees": "deg", "°": "deg", "kulma": "deg",
    "rad": "rad", "radian": "rad", "radians": "rad",
    "deg/s": "deg/s", "deg/sec": "deg/s", "°/s": "deg/s", "d/s": "deg/s", "dps": "deg/s",
    "deg_s": "deg/s", "degs": "deg/s", "degree/s": "deg/s", "degrees/s": "deg/s",
    "rad/s": "rad/s", "rad/sec": "rad/s", "rad_s": "rad/s", "rads": "rad/s",
    "s": "s", "sec": "s", "secs": "s", "second": "s", "seconds": "s",
    "ms": "ms", "msec": "ms", "millisecond": "ms", "milliseconds": "ms",
    "m": "m", "cm": "cm", "mm": "mm", "kg": "kg",
}


def canonical(unit: str) -> str:
    """Return the canonical name of a unit spelling, or raise ``KeyError``."""
    key = unit.strip().lower().replace(" ", "") if unit.strip().lower() != "n m" else "n m"
    if key in TO_SI:
        return key
    return ALIASES[key]


def to_si(values, unit: str):
    """Convert ``values`` given in ``unit`` to SI."""
    return np.asarray(values, dtype=float) * TO_SI[canonical(unit)]


def from_si(values, unit: str):
    """Convert SI ``values`` to ``unit``."""
    return np.asarray(values, dtype=float) / TO_SI[canonical(unit)]


def deg2rad(x):
    """Degrees to radians (arrays or scalars)."""
    return np.asarray(x, dtype=float) * DEG if not np.isscalar(x) else float(x) * DEG


def rad2deg(x):
    """Radians to degrees (arrays or scalars)."""
    return np.asarray(x, dtype=float) / DEG if not np.isscalar(x) else float(x) / DEG
