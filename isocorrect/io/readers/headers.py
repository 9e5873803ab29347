"""Header names of the readers' tables: the unit a name carries, the role it suggests, and
the column a ``columns`` override names."""

from __future__ import annotations

import re

from isocorrect.errors import InputError
from isocorrect.io.readers._common import UNIT_KIND
from isocorrect.units import ALIASES, canonical

_BRACKET = re.compile(r"^(.*?)\s*[\(\[\{]\s*([^\)\]\}]*?)\s*[\)\]\}]\s*$")
_TOKEN = re.compile(r"[^0-9a-zäöüß°]+")

_ROLE_WORDS = {
    "time": {"time", "t", "zeit", "aika", "msec", "millisec", "timestamp", "sec", "seconds",
             "aikaleima"},
    "angle": {"angle", "position", "pos", "kulma", "alpha", "winkel", "theta", "angle_deg"},
    "velocity": {"velocity", "speed", "vel", "nopeus", "omega", "geschwindigkeit", "alphadot"},
    "torque": {"torque", "moment", "trq", "vääntö", "drehmoment", "torq", "reading"},
}
_EXCLUDE = {"start", "end", "peak", "half", "target", "stim", "reaction", "found", "set", "rep",
            "phase", "status", "acceleration", "accel", "level", "anat", "pnt", "marker"}


def unit_from_name(name: str) -> tuple[str, str | None, str | None]:
    """Split a header into (base name, canonical unit or None, unit text as written or None).

    Understands ``Torque (N·m)``, ``Torque [ft-lb]``, ``Position(Degrees)``,
    ``velocity_deg_s``, ``time_ms``, ``Torque Nm``. A bracketed unit that is
    not known is returned with canonical None and its text, so the caller can
    refuse it.
    """
    n = name.strip().strip('"').strip()
    m = _BRACKET.match(n)
    if m and m.group(2):
        text = m.group(2)
        try:
            return m.group(1).strip(), canonical(text), text
        except KeyError:
            return m.group(1).strip(), None, text
    parts = [p for p in re.split(r"[_\s]+", n) if p]
    for k in (3, 2, 1):
        if len(parts) > k:
            tail = parts[-k:]
            for cand in ("_".join(tail), "/".join(tail), "".join(tail), " ".join(tail)):
                key = cand.lower()
                if key in ALIASES or key in UNIT_KIND:
                    try:
                        return " ".join(parts[:-k]), canonical(key), cand
                    except KeyError:
                        pass
    return n, None, None


def guess_role(base: str) -> str | None:
    """The role a header's base name suggests (None if none or ambiguous)."""
    tokens = {t for t in _TOKEN.split(base.lower()) if t}
    if not tokens or tokens & _EXCLUDE:
        return None
    torque_w = tokens & _ROLE_WORDS["torque"]
    angle_w = tokens & _ROLE_WORDS["angle"]
    if tokens & {"ref", "reference", "true", "muscle"} and torque_w:
        return "reference_torque"
    if ("limb" in tokens and angle_w) or "beta" in tokens:
        return "limb_angle"
    if tokens & {"ref", "reference", "limb"}:
        return None
    for role in ("time", "velocity", "torque", "angle"):
        if tokens & _ROLE_WORDS[role]:
            return role
    return None


def find_column(header: list[str], wanted: str, role: str, name: str) -> int:
    """Index of a column given by name (exact, then case-insensitive, then 1-based number)."""
    stripped = [h.strip() for h in header]
    if wanted in stripped:
        return stripped.index(wanted)
    low = [h.lower() for h in stripped]
    if wanted.strip().lower() in low:
        return low.index(wanted.strip().lower())
    bases = [unit_from_name(h)[0].lower() for h in stripped]
    if wanted.strip().lower() in bases:
        return bases.index(wanted.strip().lower())
    if wanted.strip().isdigit() and 1 <= int(wanted) <= len(header):
        return int(wanted) - 1
    raise InputError(f"column {wanted!r} (given for {role}) is not in the header; columns are: "
                     f"{', '.join(stripped)}", path=name)
