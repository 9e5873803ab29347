"""Angle frames: how an angle written in a file maps to the model frame.

The model frame (docs/physics.md §1): origin at the ergometer axis, x horizontal
(the direction the subject faces), y up, angles counter-clockwise from +x.
An export writes the arm angle in its own terms (knee flexion in anatomical
degrees, a machine's system degrees...). A frame is one sign and one zero:

    α_model = sign · (angle_file − zero_deg)          (degrees, then × π/180)

and its inverse ``angle_file = sign · α_model_deg + zero_deg`` (sign is ±1).
Velocity and torque follow the same sign: a file velocity is
``d angle_file / dt``, so ``α̇ = sign · velocity_file``; a file torque is taken
as positive when it pushes the angle the file counts as positive, so
``torque_model = sign · torque_file`` (positive counter-clockwise in the
model frame).

Presets (subject sitting, facing +x, seen from the side the arm is on):

``model``
    The file already speaks the model frame (sign +1, zero 0). Default for
    plain CSV and for files written by isocorrect.
``knee``
    Knee flexion in anatomical degrees: 0 = full extension (shank horizontal,
    pointing +x, α = 0), 90 = shank hanging vertical (α = −90°). Flexion turns
    the shank clockwise, so α = −flexion (sign −1, zero 0). Knee *extension*
    torque is positive (counter-clockwise) in the model frame. Cybex/HUMAC
    position columns are knee flexion.
``contrex-knee``
    CON-TREX MJ knee angle column: it counts extension positive with 0 at full
    extension (values from about −87 to −5 over a knee range), which is the
    model frame already (sign +1, zero 0); kept as a name so the mapping is
    explicit in what isocorrect prints.
``elbow``
    Elbow flexion, upper arm vertical beside the trunk: 0 = forearm hanging
    (α = −90°), 90 = forearm horizontal pointing +x (α = 0). Flexion turns the
    forearm counter-clockwise: α = flexion − 90 (sign +1, zero 90).
``ankle``
    Ankle plantar flexion, shank vertical: 0 = foot at a right angle to the
    shank, pointing +x (α = 0); plantar flexion turns the foot clockwise:
    α = −plantarflexion (sign −1, zero 0). Dorsiflexion is negative
    plantarflexion.

A custom frame is written ``"sign,zero"``, e.g. ``"-1,0"`` (= knee) or
``"1,90"``. Whatever frame is used is recorded in ``Session.frame`` and
printed by ``isocorrect inspect``: a frame is never applied silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isocorrect.errors import ParameterError
from isocorrect.units import DEG


@dataclass(frozen=True)
class AngleFrame:
    """One sign and one zero mapping a file's angle to the model frame.

    Parameters
    ----------
    name : str
        Preset name, or ``custom``.
    sign : float
        +1 or −1.
    zero_deg : float
        The file angle that is α = 0 in the model frame, degrees.
    description : str
        What the file angle means, in words.
    """

    name: str
    sign: float
    zero_deg: float
    description: str = ""

    def __post_init__(self):
        if self.sign not in (1.0, -1.0, 1, -1):
            raise ParameterError(f"angle frame {self.name!r}: sign must be +1 or -1, "
                                 f"not {self.sign!r}")
        if not np.isfinite(self.zero_deg):
            raise ParameterError(f"angle frame {self.name!r}: zero must be a finite number")
        object.__setattr__(self, "sign", float(self.sign))
        object.__setattr__(self, "zero_deg", float(self.zero_deg))

    def to_model_rad(self, angle_file_deg):
        """α_model = sign·(angle_file − zero_deg)·π/180, rad.

        Parameters
        ----------
        angle_file_deg : array_like
            Angle as written in the file, degrees.

        Returns
        -------
        ndarray
            α in the model frame, rad.
        """
        return self.sign * (np.asarray(angle_file_deg, dtype=float) - self.zero_deg) * DEG

    def from_model_deg(self, alpha_rad):
        """angle_file = sign·α_deg + zero_deg (the inverse of :meth:`to_model_rad`), degrees."""
        return self.sign * np.asarray(alpha_rad, dtype=float) / DEG + self.zero_deg

    def rate_to_model(self, rate_file):
        """Velocity (or torque) in the file's sense → model frame: ``sign · x`` (units kept)."""
        return self.sign * np.asarray(rate_file, dtype=float)

    def formula(self) -> str:
        """The mapping in words, e.g. ``α = −(angle − 0°)``."""
        s = "" if self.sign > 0 else "−"
        if self.zero_deg == 0:
            return f"α = {s}angle" if s else "α = angle"
        z = f"{abs(self.zero_deg):g}°"
        op = "−" if self.zero_deg > 0 else "+"
        return f"α = {s}(angle {op} {z})"

    def as_dict(self) -> dict:
        """``{"name", "sign", "zero_deg", "description", "formula"}`` for Session.frame."""
        return {"name": self.name, "sign": self.sign, "zero_deg": self.zero_deg,
                "description": self.description, "formula": self.formula()}


PRESETS: dict[str, AngleFrame] = {
    "model": AngleFrame("model", 1.0, 0.0,
                        "model frame already (deg, counter-clockwise from horizontal forward)"),
    "knee": AngleFrame("knee", -1.0, 0.0,
                       "knee flexion: 0 = full extension, 90 = shank hanging (α = −flexion)"),
    "contrex-knee": AngleFrame("contrex-knee", 1.0, 0.0,
                               "CON-TREX knee angle: 0 = full extension, negative in flexion "
                               "(α = angle)"),
    "elbow": AngleFrame("elbow", 1.0, 90.0,
                        "elbow flexion, upper arm vertical: 0 = forearm hanging, 90 = forearm "
                        "horizontal (α = flexion − 90°)"),
    "ankle": AngleFrame("ankle", -1.0, 0.0,
                        "ankle plantar flexion, shank vertical: 0 = foot at right angle "
                        "(α = −plantarflexion)"),
}


#: What a turn of the limb is called where a preset knows the joint: the word for a
#: counter-clockwise (positive) turn in the model frame, then for a clockwise one.
DIRECTION_WORDS: dict[str, tuple[str, str]] = {
    "knee": ("extension", "flexion"),
    "contrex-knee": ("extension", "flexion"),
    "elbow": ("flexion", "extension"),
    "ankle": ("dorsiflexion", "plantar flexion"),
}


#: One angle convention per joint, across vendors: the clinical joint angle is
#: ``sign · α_deg + zero_deg`` of the model angle, named as the clinic names it (knee: 0 = full
#: extension, flexion positive, whether the file counts flexion (Cybex/HUMAC, Biodex) or
#: extension (CON-TREX)).
JOINT_ANGLES: dict[str, tuple[str, float, float]] = {
    "knee": ("knee flexion (0 = full extension, flexion positive)", -1.0, 0.0),
    "contrex-knee": ("knee flexion (0 = full extension, flexion positive)", -1.0, 0.0),
    "elbow": ("elbow flexion (0 = forearm hanging, flexion positive)", 1.0, 90.0),
    "ankle": ("ankle plantar flexion (0 = foot at a right angle, plantar flexion positive)",
              -1.0, 0.0),
}


def joint_of_frame(frame_spec) -> str | None:
    """The joint an angle frame names (``knee``, ``ankle``, ``elbow``, ``shoulder``, ``hip``,
    e.g. ``contrex-knee`` → ``knee``), if any: a frame given as ``"sign,zero"`` names none."""
    text = str(getattr(frame_spec, "name", frame_spec) or "").lower()
    return next((j for j in ("knee", "ankle", "elbow", "shoulder", "hip") if j in text), None)


def joint_angle_label(frame_name: str | None) -> str | None:
    """What :func:`joint_angle_deg` gives for this frame, in words (None: joint not known)."""
    entry = JOINT_ANGLES.get(str(frame_name or "").lower())
    return entry[0] if entry else None


def joint_angle_deg(frame_name: str | None, angle_model_deg):
    """A model-frame angle as the clinic's joint angle, ``sign · α_deg + zero_deg``.

    Parameters
    ----------
    frame_name : str or None
        An angle-frame preset's name (``knee``, ``contrex-knee``, ``elbow``, ``ankle``).
    angle_model_deg : array_like
        Angle in the model frame, degrees.

    Returns
    -------
    ndarray
        The joint angle in :data:`JOINT_ANGLES`' convention, degrees; NaN where the frame
        does not say which joint it is.
    """
    a = np.asarray(angle_model_deg, dtype=float)
    entry = JOINT_ANGLES.get(str(frame_name or "").lower())
    if entry is None:
        return np.full(a.shape, np.nan)
    return entry[1] * a + entry[2]


def direction_words(frame_name: str | None) -> tuple[str, str]:
    """Words for a counter-clockwise and a clockwise turn in the model frame.

    Parameters
    ----------
    frame_name : str or None
        An angle-frame preset's name.

    Returns
    -------
    tuple of str
        ``("extension", "flexion")`` for the knee presets, ``("flexion", "extension")``
        for the elbow, ``("dorsiflexion", "plantar flexion")`` for the ankle;
        ``("ccw", "cw")`` where the frame does not say which joint it is.
    """
    return DIRECTION_WORDS.get(str(frame_name or "").lower(), ("ccw", "cw"))


def get_frame(spec: "str | AngleFrame | None", default: str = "model") -> AngleFrame:
    """Resolve a frame from a preset name, a ``"sign,zero"`` string, or an AngleFrame.

    Parameters
    ----------
    spec : str, AngleFrame or None
        ``None`` gives ``default``.
    default : str
        Preset used when ``spec`` is None.

    Raises
    ------
    ParameterError
        Unknown preset, or a custom form that is not ``sign,zero`` with sign ±1.
    """
    if isinstance(spec, AngleFrame):
        return spec
    if spec is None:
        spec = default
    text = str(spec).strip()
    key = text.lower()
    if key in PRESETS:
        return PRESETS[key]
    if "," in text:
        parts = [p.strip() for p in text.split(",")]
        if len(parts) == 2:
            try:
                sign, zero = float(parts[0]), float(parts[1])
            except ValueError:
                sign = zero = None
            if sign is not None:
                if sign not in (1.0, -1.0):
                    raise ParameterError(f"angle frame {text!r}: the sign must be 1 or -1")
                return AngleFrame("custom", sign, zero,
                                  f"custom: α = {'' if sign > 0 else '−'}(angle − {zero:g}°)")
    raise ParameterError(f"unknown angle frame {text!r}: use one of "
                         f"{', '.join(PRESETS)} or 'sign,zero' (e.g. '-1,0')")
