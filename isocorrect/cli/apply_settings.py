"""The options ``apply`` and ``report`` share (how a session is corrected), declared once,
and the settings they give (:class:`~isocorrect.correct.settings.ApplySettings`).

Both commands take :data:`SETTINGS_OPTIONS` through
:func:`~isocorrect.cli.options.shared_options` and build their settings with
:func:`settings_from_options`; :data:`FLAGS` and :data:`REWORD` word the library's messages
as these options.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import parse_pairs, parse_set

#: Library parameters → this command's options (for the words of errors and warnings).
FLAGS = {"E": "--E", "phi_deg": "--phi-deg", "arm_length_m": ("--arm-length-cm", 100),
         "limb_com_m": ("--limb-com-cm", 100), "gravity_model": "--gravity",
         "noise_nm": "--noise-nm", "params": "--set", "out_dir": "--out",
         "fs_hz": "--column time=NAME", "session_key": "--session"}

#: Library hints at options apply does not have, in apply's words.
REWORD = {" or give the sampling rate with `fs_hz`": " (apply needs a time column; "
          "isocorrect inspect --fs reads a table without one)"}

#: The options of a correction, in the order ``--help`` lists them: (name, type, option).
SETTINGS_OPTIONS = (
    ("calibration", Optional[Path], O.CALIBRATION),
    ("offset_cm", Optional[float], typer.Option(None, "--offset-cm", metavar="CM", help="Offset d of the joint centre from the axis, cm.")),
    ("arm_length_cm", Optional[float], O.arm_length_cm()),
    ("phi_deg", Optional[float], typer.Option(None, "--phi-deg", metavar="DEG", help="Direction of the joint centre from the axis, model frame, deg.")),
    ("e_rel", Optional[float], typer.Option(None, "--E", metavar="E", help="Relative offset E = d/l_e (instead of --offset-cm).")),
    ("offset_sd_cm", Optional[float], typer.Option(None, "--offset-sd-cm", metavar="CM", help="SD of the offset, cm.")),
    ("e_sd", Optional[float], typer.Option(None, "--E-sd", metavar="SD", help="SD of E.")),
    ("phi_sd_deg", Optional[float], typer.Option(None, "--phi-sd-deg", metavar="DEG", help="SD of φ, deg.")),
    ("limb_mass_kg", Optional[float], O.limb_mass_kg()),
    ("limb_mass_sd_kg", Optional[float], typer.Option(None, "--limb-mass-sd-kg", metavar="KG", help="SD of the limb mass, kg.")),
    ("limb_com_cm", Optional[float], O.LIMB_COM_CM),
    ("limb_com_sd_cm", Optional[float], typer.Option(None, "--limb-com-sd-cm", metavar="CM", help="SD of the centre of mass, cm.")),
    ("body_mass_kg", Optional[float], typer.Option(None, "--body-mass-kg", metavar="KG", help="Body mass, kg: limb mass, COM and inertia from --anthropometry.")),
    ("anthropometry", str, typer.Option("dempster-winter:leg-foot", "--anthropometry", metavar="TABLE:SEGMENT", help="Segment table TABLE:SEGMENT (Dempster via Winter 2009, Table 4.1): leg-foot, leg, thigh, forearm-hand, forearm, upper-arm, total-arm.")),
    ("segment_length_cm", Optional[float], typer.Option(None, "--segment-length-cm", metavar="CM", help="Segment length for the table (knee: femoral condyle to malleolus), cm.")),
    ("height_cm", Optional[float], typer.Option(None, "--height-cm", metavar="CM", help="Body height, cm (segment length from it when not measured).")),
    ("gravity", Optional[str], O.gravity("none | perfect | weigh | table", "the table removed when the file is not corrected and holds one; none when it is not corrected (warns if no limb mass: the weight stays in the torque); perfect otherwise (warns when the file does not say).")),
    ("weigh_angle_deg", Optional[float], O.WEIGH_ANGLE_DEG),
    ("effects", Optional[str], typer.Option(None, "--effects", metavar="NAMES", help="More effects: strap,friction,inertia or a --effect-file effect (parameters with --set).")),
    ("effect_file", Optional[List[Path]], O.EFFECT_FILE),
    ("set_", Optional[List[str]], O.set_option()),
    ("noise_nm", Optional[float], typer.Option(None, "--noise-nm", metavar="NM", help="Sensor-noise SD, N·m (default: estimated from each file).")),
    ("level", float, typer.Option(0.95, "--level", metavar="P", help="Coverage of the error bounds.")),
    ("angle_frame", Optional[str], O.ANGLE_FRAME),
    ("column", Optional[List[str]], O.COLUMN),
    ("unit", Optional[List[str]], O.UNIT),
    ("session", Optional[str], typer.Option(None, "--session", metavar="KEY", help="A session key for inputs whose files give no test date (one test day, e.g. 2025-08-21 or visit-2): ratios pair only sessions of one key; recorded in the provenance.")),
    ("show_personal", bool, O.SHOW_PERSONAL),
)


def settings_from_options(kw: dict):
    """The settings of the shared options' values ``kw`` (as the command received them;
    ``effect_file`` already loaded and taken out).

    Returns
    -------
    ApplySettings
    """
    from isocorrect.cli import checks

    kw = dict(kw)
    show_personal = kw.pop("show_personal")
    session = kw.pop("session")
    kw["columns"] = parse_pairs(kw.pop("column"), "--column")
    kw["units"] = parse_pairs(kw.pop("unit"), "--unit")
    kw.pop("effect_file", None)
    settings = build_settings(**kw)
    settings.include_personal = show_personal
    settings.session_key = checks.session_key(session)
    return settings


def build_settings(*, calibration, offset_cm, arm_length_cm, phi_deg, e_rel, offset_sd_cm,
                   e_sd, phi_sd_deg, limb_mass_kg, limb_mass_sd_kg, limb_com_cm,
                   limb_com_sd_cm, body_mass_kg, anthropometry, segment_length_cm, height_cm,
                   gravity, weigh_angle_deg, effects, set_, noise_nm, level, angle_frame,
                   columns, units):
    """Turn command-line options into :class:`~isocorrect.correct.settings.ApplySettings`
    (:func:`~isocorrect.correct.settings.settings_from_values`); its errors and notes name
    the library's keywords, which the command worded as its options when it prints them.

    Raises
    ------
    UsageError, ParameterError
        Conflicting or missing options, values out of range (checked before
        any file is read).
    """
    from isocorrect.correct.settings import settings_from_values

    given = parse_set(set_)
    effect_names = [e for e in (effects or "").replace("+", ",").split(",") if e.strip()]
    return settings_from_values(
        calibration=calibration, offset_cm=offset_cm, arm_length_cm=arm_length_cm,
        phi_deg=phi_deg, E=e_rel, offset_sd_cm=offset_sd_cm, E_sd=e_sd,
        phi_sd_deg=phi_sd_deg, limb_mass_kg=limb_mass_kg, limb_mass_sd_kg=limb_mass_sd_kg,
        limb_com_cm=limb_com_cm, limb_com_sd_cm=limb_com_sd_cm, body_mass_kg=body_mass_kg,
        anthropometry=anthropometry, segment_length_cm=segment_length_cm,
        height_cm=height_cm, gravity=gravity, weigh_angle_deg=weigh_angle_deg,
        effects=effect_names, params=given, noise_nm=noise_nm, level=level,
        angle_frame=angle_frame, columns=columns, units=units,
        sources=_sources(offset_cm=offset_cm, arm_length_cm=arm_length_cm, e_rel=e_rel,
                         calibration=calibration, body_mass_kg=body_mass_kg,
                         anthropometry=anthropometry, limb_mass_kg=limb_mass_kg,
                         limb_com_cm=limb_com_cm, given=given))


def _sources(*, offset_cm, arm_length_cm, e_rel, calibration, body_mass_kg, anthropometry,
             limb_mass_kg, limb_com_cm, given) -> dict[str, str]:
    """How each value was given (keywords in backticks, worded as the options when printed),
    for the words of the implausible-value warnings."""
    sources = {}
    if offset_cm is not None:
        if arm_length_cm is None:  # refused by the library: nothing to word
            return sources
        sources["E"] = f"`offset_cm` {offset_cm:g} with `arm_length_cm` {arm_length_cm:g}"
    elif e_rel is not None:
        sources["E"] = f"`E` {e_rel:g}"
    elif calibration is not None:
        sources["E"] = f"the calibration {Path(calibration).name}"
    if body_mass_kg is not None:
        for k in ("limb_mass_kg", "limb_com_m", "limb_inertia_kgm2"):
            sources[k] = f"`body_mass_kg` {body_mass_kg:g} and the {anthropometry} table"
        if limb_mass_kg is not None:
            sources.pop("limb_mass_kg")
        if limb_com_cm is not None:
            sources.pop("limb_com_m")
        if "limb_inertia_kgm2" in given:
            sources.pop("limb_inertia_kgm2")
    return sources
