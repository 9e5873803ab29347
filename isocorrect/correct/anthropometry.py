"""Published segment tables: limb mass, centre of mass and inertia from body mass.

Source
------
Dempster's cadaver data as tabulated by Winter (2009), *Biomechanics and Motor
Control of Human Movement*, 4th ed., Wiley, Table 4.1 ("Anthropometric data"):
segment mass as a fraction of body mass, centre-of-mass location as a fraction
of the segment length from the proximal end, and radius of gyration about the
proximal end as a fraction of the segment length. Segment lengths as fractions
of body height (when only the height is known) are from Drillis & Contini via
Winter (2009), Fig. 4.1.

Formulas (L = segment length, M = body mass)::

    m   = f_m · M                   (segment mass, kg)
    l_G = f_G · L                   (joint centre → centre of mass, m)
    I   = m · (ρ_p · L)²            (moment of inertia about the joint, kg·m²)
    L   = f_H · H                   (when only the height H is given)

These are population averages from a handful of elderly male cadavers; the
spread between people is large. :func:`segment_parameters` therefore returns
default standard deviations of 10 % of the mass and 5 % of the centre-of-mass
distance (rough, documented choices, overridden by the user's own SDs) so that
the error bounds of a correction say how little the table knows about one
person.

References
----------
Winter, D. A. (2009). Biomechanics and Motor Control of Human Movement (4th ed.).
Wiley. Table 4.1 and Fig. 4.1.
Dempster, W. T. (1955). Space requirements of the seated operator. WADC-TR-55-159.
"""

from __future__ import annotations

from dataclasses import dataclass

from isocorrect.errors import ParameterError


@dataclass(frozen=True)
class Segment:
    """One row of the table.

    Attributes
    ----------
    name : str
        Key used on the command line (``leg-foot``).
    description : str
        Segment definition (end points of its length).
    mass_fraction : float
        Segment mass / body mass.
    com_fraction : float
        Centre of mass from the proximal end / segment length.
    gyration_proximal_fraction : float
        Radius of gyration about the proximal end / segment length.
    length_height_fraction : float
        Segment length / body height (Drillis & Contini).
    """

    name: str
    description: str
    mass_fraction: float
    com_fraction: float
    gyration_proximal_fraction: float
    length_height_fraction: float


#: Dempster via Winter (2009) Table 4.1 (length fractions from Fig. 4.1).
DEMPSTER_WINTER: dict[str, Segment] = {s.name: s for s in (
    Segment("leg-foot", "shank and foot: femoral condyles to medial malleolus (knee)",
            0.061, 0.606, 0.735, 0.246),
    Segment("leg", "shank: femoral condyles to medial malleolus", 0.0465, 0.433, 0.528, 0.246),
    Segment("thigh", "thigh: greater trochanter to femoral condyles (hip)",
            0.100, 0.433, 0.540, 0.245),
    Segment("forearm-hand", "forearm and hand: elbow axis to ulnar styloid (elbow)",
            0.022, 0.682, 0.827, 0.146),
    Segment("forearm", "forearm: elbow axis to ulnar styloid", 0.016, 0.430, 0.526, 0.146),
    Segment("upper-arm", "upper arm: glenohumeral axis to elbow axis (shoulder)",
            0.028, 0.436, 0.542, 0.186),
    Segment("total-arm", "whole arm: glenohumeral joint to ulnar styloid",
            0.050, 0.530, 0.645, 0.332),
)}

#: Table names accepted by ``--anthropometry``.
TABLES = {"dempster-winter": DEMPSTER_WINTER}

#: Default relative standard deviations of table estimates (see module docstring).
MASS_REL_SD = 0.10
COM_REL_SD = 0.05


def get_segment(spec: str) -> Segment:
    """Look up ``"dempster-winter:leg-foot"`` (or just ``"leg-foot"``).

    Raises
    ------
    ParameterError
        For an unknown table or segment, naming the choices.
    """
    table_name, _, seg = spec.strip().lower().rpartition(":")
    table_name = table_name or "dempster-winter"
    if table_name not in TABLES:
        raise ParameterError(f"anthropometric table {table_name!r}: choose {', '.join(TABLES)}")
    table = TABLES[table_name]
    if seg not in table:
        raise ParameterError(
            f"segment {seg!r} is not in table {table_name}: choose {', '.join(table)}")
    return table[seg]


def segment_parameters(body_mass_kg: float, segment: str = "leg-foot", *,
                       segment_length_m: float | None = None,
                       height_m: float | None = None) -> dict[str, float]:
    """Limb mass, centre of mass and inertia about the joint from body mass.

    Parameters
    ----------
    body_mass_kg
        Whole-body mass, kg.
    segment
        ``table:segment`` key, default ``dempster-winter:leg-foot`` (knee).
    segment_length_m
        Measured segment length, m (preferred).
    height_m
        Body height, m, used for the length when it was not measured.

    Returns
    -------
    dict
        ``limb_mass_kg``, ``limb_com_m``, ``limb_inertia_kgm2`` and the default
        ``limb_mass_sd_kg``, ``limb_com_sd_m``; ``limb_com_m`` and the inertia
        are absent when neither a length nor a height was given.

    Raises
    ------
    ParameterError
        Non-positive or non-finite inputs, unknown table.
    """
    seg = get_segment(segment)
    if not (body_mass_kg > 0 and body_mass_kg < 500):
        raise ParameterError(f"body mass {body_mass_kg!r} kg: give a positive mass below 500 kg")
    length = segment_length_m
    if length is None and height_m is not None:
        if not (0.3 < height_m < 3.0):
            raise ParameterError(f"height {height_m!r} m is not a plausible body height")
        length = seg.length_height_fraction * height_m
    if length is not None and not (0 < length < 2.0):
        raise ParameterError(f"segment length {length!r} m: give a positive length below 2 m")
    m = seg.mass_fraction * body_mass_kg
    out = {"limb_mass_kg": m, "limb_mass_sd_kg": MASS_REL_SD * m}
    if length is not None:
        com = seg.com_fraction * length
        out["limb_com_m"] = com
        out["limb_com_sd_m"] = COM_REL_SD * com
        out["limb_inertia_kgm2"] = m * (seg.gyration_proximal_fraction * length) ** 2
    return out


__all__ = ["Segment", "DEMPSTER_WINTER", "TABLES", "get_segment", "segment_parameters"]
