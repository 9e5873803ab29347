"""Everything that decides a correction (:class:`ApplySettings`), and building it from values.

:func:`settings_from_values` turns plain Python values (an offset in cm, a limb mass, a
calibration file...) into checked settings before any file is read; one
:class:`ApplySettings` serves a whole batch and builds each file's model
(:meth:`ApplySettings.model_for`) and uncertainty. Messages name the keywords of
:func:`settings_from_values` in backticks (```limb_mass_kg```), which the command line
turns into its options.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from isocorrect import __version__
from isocorrect.calibrate.schema import load_calibration
from isocorrect.correct.anthropometry import get_segment, segment_parameters
from isocorrect.correct.gravity import gravity_for
from isocorrect.correct.uncertainty import Uncertainty, parameter_steps
from isocorrect.physics.effects import CATALOGUE, Gravity
from isocorrect.errors import ParameterError, UsageError
from isocorrect.io.write import file_sha256, to_plain
from isocorrect.messages import note
from isocorrect.physics.model import Model


#: The limb's parameters (those of the limb-weight effect): dropped where no limb is used.
LIMB_PARAMS = Gravity.limb_parameters


@dataclass
class ApplySettings:
    """Everything that decides a correction, picklable (one instance serves a batch).

    Attributes
    ----------
    params : dict
        Model parameters by their public names (``E``, ``phi_deg``,
        ``arm_length_m``, ``limb_mass_kg``, ``limb_com_m``, ``weigh_angle_deg``,
        strap/friction/inertia parameters...).
    sd : dict
        Parameter name → SD (same units).
    blocks : list of (names, cov)
        Correlated uncertainties, e.g. (("E", "phi_deg"), calibration cov).
    effects : tuple of str
        Effects beyond offset and gravity (``strap``, ``friction``, ``inertia``).
    gravity : str or None
        What the ergometer did about gravity (``none|perfect|weigh|table``,
        or ``table_in_reading``); None: decided from the file, see
        :meth:`gravity_for` (a file that is not gravity-corrected but holds
        the machine's table has that table removed from its reading).
    noise_nm : float or None
        Sensor noise SD (None: estimated per file).
    level : float
        Coverage of the bounds.
    columns, angle_frame, units
        Passed to the reader.
    peak_smooth_s : float
        Savitzky–Golay (cubic) window for peak torque, s: the time bound; a
        dynamic movement's window also spans at most 3° of rotation
        (:func:`isocorrect.correct.outcomes.peak_widths`).
    notes : list of str
        Where the values came from (calibration file, anthropometric table).
    include_personal : bool
        Keep a personal prefix of the input's file name (a Cybex export's
        subject name) in the summary and provenance (default False).
    calibration_sha256 : str or None
        SHA-256 of the calibration file the offset came from (recorded in the
        provenance; part of :meth:`fingerprint`).
    sources : dict
        Parameter name → how the user gave it, its keywords in backticks (``{"E":
        "`offset_cm` 30 with `arm_length_cm` 40"}``); only for the words of
        the warnings about implausible values (:func:`plausibility_warnings`).
    session_key : str or None
        A session key for inputs whose files give no test date (``apply --session``):
        recorded in the provenance's ``session`` (``key``); the ratios pair only the
        sessions of one key (docs/summarize.md). Part of :meth:`fingerprint` when given.
    body_mass_kg : float or None
        The subject's body mass, for peak torque per body mass (N·m/kg, % BW); personal:
        :meth:`fingerprint` records only that one was given.
    limb_from_table : tuple of str
        The limb's parameters (``limb_mass_kg``, ``limb_com_m``) taken from an
        anthropometric table, not given: a population average, warned on every file whose
        correction uses it (:mod:`isocorrect.correct.assumptions`).
    """

    params: dict[str, Any] = field(default_factory=dict)
    sd: dict[str, float] = field(default_factory=dict)
    blocks: list[tuple[tuple[str, ...], Any]] = field(default_factory=list)
    effects: tuple[str, ...] = ()
    gravity: str | None = None
    noise_nm: float | None = None
    level: float = 0.95
    columns: dict[str, str] | None = None
    angle_frame: str | None = None
    units: dict[str, str] | None = None
    calibration_angle_frame: str | None = None
    peak_smooth_s: float = 0.1
    notes: list[str] = field(default_factory=list)
    include_personal: bool = False
    calibration_sha256: str | None = None
    sources: dict[str, str] = field(default_factory=dict)
    session_key: str | None = None
    body_mass_kg: float | None = None
    limb_from_table: tuple[str, ...] = ()

    def fingerprint(self) -> dict[str, Any]:
        """Everything in these settings that changes an output, JSON-friendly.

        Model parameters, their SDs and covariance blocks, effects, gravity
        model, noise, coverage, reader options, peak smoothing, whether personal
        name prefixes are kept, the calibration file's hash, and the tool
        version. Recorded in every output's provenance (``settings``), so that a
        batch redoes a file whose outputs were made with other settings.
        """
        return to_plain({
            "params": self.params, "sd": self.sd,
            "blocks": [[list(names), cov] for names, cov in self.blocks],
            "effects": list(self.effects), "gravity": self.gravity,
            "noise_nm": self.noise_nm, "level": self.level, "columns": self.columns,
            "angle_frame": self.angle_frame, "units": self.units,
            "calibration_angle_frame": self.calibration_angle_frame,
            "peak_smooth_s": self.peak_smooth_s, "include_personal": self.include_personal,
            "calibration_sha256": self.calibration_sha256, "version": __version__,
            # only when given: the fingerprints of the outputs made without one are unchanged
            **({"session_key": self.session_key} if self.session_key is not None else {}),
            # personal: whether one was given, not the value (and only then: the fingerprints
            # of the outputs made without one are unchanged)
            **({"body_mass": "given"} if self.body_mass_kg is not None else {}),
        }, sort_keys=True)

    def fingerprint_sha256(self) -> str:
        """SHA-256 of :meth:`fingerprint` (canonical JSON: sorted keys)."""
        text = json.dumps(self.fingerprint(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def gravity_for(self, session) -> tuple[str, list[str], list[str]]:
        """The ergometer's gravity model for one session, with the notes and warnings
        that say why (:func:`isocorrect.correct.gravity.gravity_for`)."""
        return gravity_for(self.gravity, self.params, session)

    def model_for(self, session):
        """The model for one session (its gravity table when the gravity model uses it;
        see :meth:`gravity_for`).

        Raises
        ------
        InputError
            ``table`` asked for but the file has no gravity table.
        ParameterError
            Bad parameter values (E ≥ 1, negative mass...), or ``weigh`` or a
            table applied by the machine without a limb mass.
        """
        params = dict(self.params)
        gravity, _, _ = self.gravity_for(session)
        has_mass = float(params.get("limb_mass_kg", 0.0) or 0.0) > 0
        if gravity in ("weigh", "table") and not has_mass:
            raise ParameterError(
                f"`gravity` {gravity} needs the limb: give `limb_mass_kg` and `limb_com_cm` "
                "(or `body_mass_kg` with a segment length)", param="limb_mass_kg")
        effects = ["offset"]
        if gravity == "table_in_reading":
            for k in LIMB_PARAMS:
                params.pop(k, None)
        if has_mass or gravity != "perfect":
            effects.append("gravity")
            params["gravity_model"] = gravity
            if gravity in ("table", "table_in_reading"):
                params["gravity_table"] = session.gravity_table
        else:
            for k in LIMB_PARAMS:
                params.pop(k, None)
        effects.extend(e for e in self.effects if e not in effects)
        return Model(effects, **params)

    def uncertainty(self, model=None) -> Uncertainty:
        """The :class:`Uncertainty` of these settings; for ``model``, without the SDs of
        the limb when that model does not use the limb (no gravity effect, or the
        file's own table removed: ``table_in_reading``)."""
        sd = self.sd
        if model is not None and (not model.has_weight
                                  or model.gravity_model == "table_in_reading"):
            sd = {k: v for k, v in sd.items() if k not in LIMB_PARAMS}
        return Uncertainty.build(sd, self.blocks, self.noise_nm, self.level)



# -- settings from plain values ------------------------------------------------------

#: The ergometer gravity models a user states (``table_in_reading`` is chosen by
#: ``table`` itself, only for a file that is not gravity-corrected: asked for directly
#: it could remove a table twice).
USER_GRAVITY_MODELS = ("none", "perfect", "weigh", "table")

#: Parameters with keywords of their own: ``params`` refuses them (no silent override).
DEDICATED_PARAMS = {
    "E": "`E` or `offset_cm` with `arm_length_cm`, or `calibration`",
    "phi_deg": "`phi_deg`, or `calibration`",
    "arm_length_m": "`arm_length_cm`",
    "limb_mass_kg": "`limb_mass_kg` or `body_mass_kg`",
    "limb_com_m": "`limb_com_cm` or `body_mass_kg` with a segment length",
    "weigh_angle_deg": "`weigh_angle_deg`",
    "gravity_model": "`gravity`",
    "gravity_table": "`gravity` table: the table comes from each file",
}


@dataclass
class _Offset:
    """E, φ and the arm length with their uncertainty, and where they came from."""

    params: dict[str, Any] = field(default_factory=dict)
    sd: dict[str, float] = field(default_factory=dict)
    blocks: list = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    calibration_angle_frame: str | None = None


def _offset_from_calibration(calibration, arm_m, angle_frame) -> _Offset:
    """The offset of a calibration file, rescaled to ``arm_m`` when that is given."""
    out = _Offset()
    cal = load_calibration(calibration)
    E, phi, cov = float(cal.E), float(cal.phi_deg), np.asarray(cal.cov, float)
    arm_cal = float(cal.arm_length_m)
    if arm_m is not None and abs(arm_m - arm_cal) > 1e-9:
        # the joint centre stays where it is: E scales with 1 / l_e
        k = arm_cal / arm_m
        E *= k
        cov = cov * np.array([[k * k, k], [k, 1.0]])
        out.notes.append(note("correct.offset_rescaled",
                              f"E rescaled from the calibration's arm length "
                              f"{arm_cal * 100:g} cm to {arm_m * 100:g} cm", value=E))
    else:
        arm_m = arm_cal
    out.params.update(E=E, phi_deg=phi, arm_length_m=arm_m)
    out.blocks.append((("E", "phi_deg"), cov))
    if angle_frame is None and getattr(cal, "angle_frame", None):
        cal_frame = None if cal.angle_frame in ("model", "") else cal.angle_frame
        out.calibration_angle_frame = cal_frame
        if cal_frame:
            out.notes.append(note("correct.calibration_frame_used",
                                  f"the calibration's angle frame {cal_frame} is used for "
                                  "plain tables without a frame of their own; vendor exports "
                                  "are read in their own frames (φ is in the model frame "
                                  "either way)", value=cal_frame))
    elif angle_frame is not None and cal.angle_frame and angle_frame != cal.angle_frame:
        # φ is in the model frame whatever the files' frames: a calibration made on one
        # machine applies to files read in another frame
        out.notes.append(note("correct.calibration_frame_differs",
                              f"`angle_frame` {angle_frame} differs from the calibration "
                              f"run's frame {cal.angle_frame}; φ is in the model frame either "
                              "way", value=cal.angle_frame))
    out.notes.append(note("correct.offset_from_calibration",
                          f"offset from {Path(calibration).name} ({cal.method}): "
                          f"E = {E:.4f}, φ = {phi:.1f}°", value=E))
    if not getattr(cal, "identifiable", True):
        out.notes.append(note("correct.calibration_not_identifiable",
                              "the calibration says its data could not pin E and φ"))
    return out


def _offset_given(offset_cm, arm_m, phi_deg, E, offset_sd_cm, E_sd, phi_sd_deg) -> _Offset:
    """The offset from its values (``offset_cm`` with the arm length, or ``E``) and SDs."""
    out = _Offset()
    if phi_deg is None:
        raise UsageError("`phi_deg` is needed with `offset_cm`/`E` (direction of the joint "
                         "centre from the axis, model frame)", param="phi_deg")
    if offset_cm is not None:
        if arm_m is None:
            raise UsageError("`offset_cm` needs `arm_length_cm` (E = offset / arm length)",
                             param="arm_length_cm")
        E = offset_cm / 100.0 / arm_m
    else:
        E = float(E)
        if arm_m is None:
            arm_m = 0.40
            out.notes.append(note("correct.arm_length_assumed",
                                  "arm length not given: 40 cm assumed (matters only for "
                                  "strap and friction)", value=arm_m))
    out.params.update(E=E, phi_deg=float(phi_deg), arm_length_m=arm_m)
    if offset_sd_cm is not None and E_sd is not None:
        raise UsageError("give either `offset_sd_cm` or `E_sd`, not both", param="E_sd")
    if offset_sd_cm is not None:
        out.sd["E"] = offset_sd_cm / 100.0 / arm_m
    if E_sd is not None:
        out.sd["E"] = E_sd
    if phi_sd_deg is not None:
        out.sd["phi_deg"] = phi_sd_deg
    return out


def _offset(*, calibration, offset_cm, arm_length_cm, phi_deg, E, offset_sd_cm, E_sd,
            phi_sd_deg, angle_frame) -> _Offset:
    """The offset from a calibration file or from its values, the conflicts refused."""
    manual = offset_cm is not None or E is not None
    if calibration is not None and manual:
        raise UsageError("give the offset either with `calibration` or with `offset_cm`/`E`, "
                         "not both", param="calibration")
    if offset_cm is not None and E is not None:
        raise UsageError("give either `offset_cm` (with `arm_length_cm`) or `E`, not both",
                         param="E")
    arm_m = None if arm_length_cm is None else arm_length_cm / 100.0
    if arm_m is not None and not arm_m > 0:
        raise ParameterError(f"`arm_length_cm` {arm_length_cm:g}: the arm length must be "
                             "positive", param="arm_length_cm", value=arm_length_cm)
    if calibration is not None:
        if phi_deg is not None:
            raise UsageError("`phi_deg` conflicts with `calibration` (the file holds φ)",
                             param="phi_deg")
        out = _offset_from_calibration(calibration, arm_m, angle_frame)
        if E_sd is not None or phi_sd_deg is not None or offset_sd_cm is not None:
            raise UsageError("the SDs of E and φ come from `calibration`; do not also give "
                             "`E_sd`/`phi_sd_deg`/`offset_sd_cm`", param="calibration")
        return out
    if manual:
        return _offset_given(offset_cm, arm_m, phi_deg, E, offset_sd_cm, E_sd, phi_sd_deg)
    raise UsageError("give the offset: `calibration` FILE, or `offset_cm` D `arm_length_cm` "
                     "L `phi_deg` PHI (or `E` with `phi_deg`); `E` 0 `phi_deg` 0 for none",
                     param="E")


def _limb(params: dict, sd: dict, notes: list[str], *, limb_mass_kg, limb_mass_sd_kg,
          limb_com_cm, limb_com_sd_cm, body_mass_kg, anthropometry, segment_length_cm,
          height_cm, from_table: list | None = None) -> float | None:
    """Put the limb's mass and centre of mass (given, or from an anthropometric table)
    into ``params`` and ``sd``; returns the table's limb inertia, if any. ``from_table``
    gets the names of the parameters the table gave."""
    seg_inertia = None
    from_table = [] if from_table is None else from_table
    if body_mass_kg is not None:
        seg = segment_parameters(
            body_mass_kg, anthropometry,
            segment_length_m=None if segment_length_cm is None else segment_length_cm / 100.0,
            height_m=None if height_cm is None else height_cm / 100.0)
        if limb_mass_kg is None:
            params["limb_mass_kg"] = seg["limb_mass_kg"]
            sd.setdefault("limb_mass_kg", seg["limb_mass_sd_kg"])
            from_table.append("limb_mass_kg")
        if limb_com_cm is None:
            if "limb_com_m" not in seg:
                raise UsageError("`body_mass_kg` needs `segment_length_cm` or `height_cm` for "
                                 "the centre of mass (or give `limb_com_cm`)",
                                 param="limb_com_cm")
            params["limb_com_m"] = seg["limb_com_m"]
            sd.setdefault("limb_com_m", seg["limb_com_sd_m"])
            from_table.append("limb_com_m")
        seg_inertia = seg.get("limb_inertia_kgm2")
        # body data are personal: keep only the derived limb values and the table's name
        notes.append(note("correct.limb_from_anthropometry",
                          f"limb from the {get_segment(anthropometry).name} row of Dempster "
                          "via Winter (2009) Table 4.1 (SD 10 % mass, 5 % COM unless given)",
                          value=get_segment(anthropometry).name))
    if limb_mass_kg is not None:
        params["limb_mass_kg"] = limb_mass_kg
    if limb_com_cm is not None:
        params["limb_com_m"] = limb_com_cm / 100.0
    if limb_mass_sd_kg is not None:
        sd["limb_mass_kg"] = limb_mass_sd_kg
    if limb_com_sd_cm is not None:
        sd["limb_com_m"] = limb_com_sd_cm / 100.0
    if "limb_mass_kg" in params and "limb_com_m" not in params:
        raise UsageError("`limb_mass_kg` needs `limb_com_cm` (distance joint centre → limb "
                         "centre of mass)", param="limb_com_cm")
    return seg_inertia


def _effect_parameters(params: dict, sd: dict, effects, given: dict, seg_inertia) -> tuple:
    """Add the other effects' parameters (``given``) to ``params``; the effects, checked."""
    effects = tuple(str(e).strip().lower() for e in effects if str(e).strip())
    for e in effects:
        if e in ("offset", "gravity"):
            raise UsageError(f"`effects` {e}: offset and gravity are set by their own options",
                             param="effects", value=e)
    for name in given:
        if name in DEDICATED_PARAMS:
            raise UsageError(f"`params` {name}=…: {name} has its own option "
                             f"({DEDICATED_PARAMS[name]}); give it there", param=name)
    params.update(given)
    if any(k in sd for k in ("limb_mass_kg", "limb_com_m")) and "limb_mass_kg" not in params:
        raise UsageError("`limb_mass_sd_kg`/`limb_com_sd_cm` need the limb: give "
                         "`limb_mass_kg` and `limb_com_cm` (or `body_mass_kg`)",
                         param="limb_mass_kg")
    # the table's limb inertia goes to the effect that has it as a parameter (limb inertia)
    takes_inertia = any("limb_inertia_kgm2" in {p.name for p in CATALOGUE[e].parameters}
                        for e in effects if e in CATALOGUE)
    if takes_inertia and "limb_inertia_kgm2" not in params and seg_inertia:
        params["limb_inertia_kgm2"] = seg_inertia
    return effects


def _user_gravity(gravity: str | None) -> str | None:
    """The gravity model as stated (lower case), refused unless :data:`USER_GRAVITY_MODELS`."""
    if gravity is None:
        return None
    gravity = gravity.strip().lower()
    if gravity not in USER_GRAVITY_MODELS:
        raise ParameterError(f"`gravity` {gravity!r}: choose none, perfect, weigh or table "
                             "('table' removes the file's own table from the reading by "
                             "itself when the file is not gravity-corrected)",
                             param="gravity", value=gravity)
    return gravity


def check_settings(settings: ApplySettings) -> None:
    """Check every value of ``settings`` now, before any file is read.

    The same effects as the per-file model (gravity only where it is used), so that an
    error names the model asked for; the gravity table itself comes with each file.

    Raises
    ------
    ParameterError
        A value out of range, ``weigh`` without a limb, an SD for no parameter.
    """
    check = dict(settings.params)
    g = settings.gravity or "perfect"
    has_mass = float(check.get("limb_mass_kg", 0) or 0) > 0
    if g == "weigh" and not has_mass:
        raise ParameterError(f"`gravity` {g} needs `limb_mass_kg` and `limb_com_cm`",
                             param="limb_mass_kg")
    with_gravity = "limb_mass_kg" in check or g != "perfect"
    fx = ["offset", *(["gravity"] if with_gravity else []), *settings.effects]
    if with_gravity:
        check["gravity_model"] = "perfect" if g.startswith("table") else g
    else:
        for k in LIMB_PARAMS:
            check.pop(k, None)
    parameter_steps(Model(fx, **check), settings.uncertainty())


def settings_from_values(*, calibration=None, offset_cm=None, arm_length_cm=None,
                         phi_deg=None, E=None, offset_sd_cm=None, E_sd=None, phi_sd_deg=None,
                         limb_mass_kg=None, limb_mass_sd_kg=None, limb_com_cm=None,
                         limb_com_sd_cm=None, body_mass_kg=None,
                         anthropometry="dempster-winter:leg-foot", segment_length_cm=None,
                         height_cm=None, gravity=None, weigh_angle_deg=None, effects=(),
                         params=None, noise_nm=None, level=0.95, angle_frame=None,
                         columns=None, units=None, sources=None) -> ApplySettings:
    """Checked :class:`ApplySettings` from plain values (lengths in cm, as measured).

    Parameters
    ----------
    calibration : path, optional
        A calibration file (E, φ, their covariance, the arm length); or the offset
        as ``offset_cm`` with ``arm_length_cm``, or ``E``, with ``phi_deg`` (deg, model
        frame) and optional SDs ``offset_sd_cm``/``E_sd``, ``phi_sd_deg``.
    limb_mass_kg, limb_com_cm, limb_mass_sd_kg, limb_com_sd_cm : float, optional
        The limb on the pad; or ``body_mass_kg`` with ``segment_length_cm`` or
        ``height_cm`` and an ``anthropometry`` table ``TABLE:SEGMENT``. ``body_mass_kg``
        also gives the peak torque per body mass (:attr:`ApplySettings.body_mass_kg`).
    gravity : str, optional
        What the ergometer did about gravity (:data:`USER_GRAVITY_MODELS`);
        ``weigh_angle_deg`` implies ``weigh``.
    effects : sequence of str
        More effects (``strap``, ``friction``, ``inertia``); ``params`` their parameters.
    noise_nm, level, angle_frame, columns, units
        See :class:`ApplySettings`.
    sources : dict, optional
        Parameter name → how the user gave it (:attr:`ApplySettings.sources`).

    Returns
    -------
    ApplySettings

    Raises
    ------
    UsageError
        Conflicting or missing values (``param`` names the keyword concerned).
    ParameterError
        Values out of range (``param``, ``value``).
    """
    off = _offset(calibration=calibration, offset_cm=offset_cm, arm_length_cm=arm_length_cm,
                  phi_deg=phi_deg, E=E, offset_sd_cm=offset_sd_cm, E_sd=E_sd,
                  phi_sd_deg=phi_sd_deg, angle_frame=angle_frame)
    prm, sd, notes = off.params, off.sd, off.notes
    from_table: list[str] = []
    seg_inertia = _limb(prm, sd, notes, from_table=from_table, limb_mass_kg=limb_mass_kg,
                        limb_mass_sd_kg=limb_mass_sd_kg, limb_com_cm=limb_com_cm,
                        limb_com_sd_cm=limb_com_sd_cm, body_mass_kg=body_mass_kg,
                        anthropometry=anthropometry, segment_length_cm=segment_length_cm,
                        height_cm=height_cm)
    if weigh_angle_deg is not None:
        prm["weigh_angle_deg"] = weigh_angle_deg
        if gravity is None:
            gravity = "weigh"
    effects = _effect_parameters(prm, sd, effects, dict(params or {}), seg_inertia)
    settings = ApplySettings(
        params=prm, sd=sd, blocks=off.blocks, effects=effects, gravity=_user_gravity(gravity),
        noise_nm=noise_nm, level=level, columns=columns, angle_frame=angle_frame,
        units=units, notes=notes, sources=dict(sources or {}),
        calibration_sha256=None if calibration is None else file_sha256(calibration),
        calibration_angle_frame=off.calibration_angle_frame, body_mass_kg=body_mass_kg,
        limb_from_table=tuple(from_table))
    check_settings(settings)
    return settings


__all__ = ["ApplySettings", "settings_from_values", "check_settings", "USER_GRAVITY_MODELS",
           "DEDICATED_PARAMS"]
