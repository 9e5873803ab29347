"""Which ergometer gravity model a file implies, and why.

R is the file's reading, M the torque on the arm. The ergometer may have removed the
limb's weight (a perfect weighing, a weighing at one angle, its own per-degree table)
or not; a file says so or does not. :func:`gravity_for` decides the model for one
session from what the user asked and what the file says, with the notes and warnings
that explain it; :func:`gravity_warnings` says when the weight stays in the corrected
torque. See ``docs/physics.md`` (gravity).
"""

from __future__ import annotations

import numpy as np

from isocorrect.errors import InputError, ParameterError
from isocorrect.messages import Message, note, warning

#: The ergometer gravity models a correction accepts (see :func:`gravity_for`).
GRAVITY_MODELS = ("none", "perfect", "weigh", "table", "table_in_reading")


def gravity_for(gravity: str | None, params: dict, session) -> tuple[str, list[str], list[str]]:
    """The ergometer's gravity model for one session, with the notes and warnings that say why.

    - not gravity-corrected (``session.gravity_corrected`` False) with the machine's
      own per-degree table: by default, and with ``"table"``, the table is removed
      from the reading, ``table_in_reading``: C = (R − G_table(α))/V, no limb mass
      (the table is the machine's passive weighing, −V m g l_G cos β);
    - corrected by its table: ``table`` keeps R = M − G_table (limb from the mass);
    - not corrected, no table: ``none`` (m g l_G cos β added back);
    - the file does not say (Cybex/HUMAC, plain tables): ``perfect``, with a warning;
    - corrected: ``perfect`` (C = R/V + ΔG with a limb mass, R/V without).

    Parameters
    ----------
    gravity : str or None
        The model asked for (:data:`GRAVITY_MODELS`); None: decided from the file.
    params : dict
        The model parameters (``limb_mass_kg`` decides whether a limb is given).
    session : Session

    Returns
    -------
    (gravity_model, notes, warnings)

    Raises
    ------
    ParameterError
        Unknown gravity model.
    InputError
        A table asked for but the file has none.
    """
    notes: list[Message] = []
    warns: list[Message] = []
    has_mass = float(params.get("limb_mass_kg", 0.0) or 0.0) > 0
    has_table = session.gravity_table is not None
    corrected = session.gravity_corrected
    removed = ("the file is not gravity-corrected, so the machine's own gravity table (its "
               "passive weighing per degree, arm and pad included) is removed from the "
               "reading: C = (R − G_table)/V; no limb mass needed")
    if gravity is None:
        if corrected is False and has_table:
            gravity = "table_in_reading"
            notes.append(note("correct.gravity_table_removed", removed + (" (the limb mass given is not used; `gravity` none "
                                    "would add m·g·l_G·cos β back instead)" if has_mass
                                    else ""), value="table_in_reading"))
        elif corrected is False:
            gravity = "none"
        else:
            gravity = "perfect"
            if corrected is None:
                warns.append(_assumed_removed(has_mass))
    gravity = str(gravity).lower()
    if gravity not in GRAVITY_MODELS:
        raise ParameterError(f"`gravity` {gravity!r}: choose none, perfect, weigh or table")
    if gravity in ("table", "table_in_reading") and not has_table:
        raise InputError(f"`gravity` {gravity}: this file holds no gravity table",
                         path=session.source)
    if gravity == "table_in_reading" and corrected is True:
        # the machine already removed its table: removing it again doubles the weight
        raise ParameterError(
            "gravity model 'table_in_reading' removes the file's table from the reading, "
            "but the file says its reading is already gravity-corrected; use 'table'",
            path=session.source)
    if gravity == "table" and corrected is False:
        gravity = "table_in_reading"
        notes.append(note("correct.gravity_table_removed", "`gravity` table: " + removed
                          + (" (`limb_mass_kg`/`limb_com_cm` given are not used)"
                             if has_mass else ""), value="table_in_reading"))
    elif gravity == "table" and corrected is None:
        warns.append(warning("correct.gravity_table_assumed_applied",
                             "the file does not say whether its gravity table was applied: "
                             "taken as applied (R = M − G_table), the limb weight modelled "
                             "from the mass", value="table"))
    return gravity, notes, warns


def _assumed_removed(has_mass: bool) -> Message:
    """The warning that a file which does not say so is taken as gravity-corrected."""
    return warning("correct.gravity_assumed_removed",
                   "the file does not say whether the ergometer removed the limb's "
                   "weight: assumed it did, as a perfect weighing (`gravity` perfect"
                   + (", C = R/V + ΔG" if has_mass else "; without a limb mass C = R/V")
                   + "); if it did not, the weight stays in the corrected torque: give "
                   "`gravity` none with the limb (or `gravity` weigh/table) to state it",
                   value="perfect")


def gravity_warnings(session, model) -> list[Message]:
    """Warnings when a reading that is not gravity-corrected keeps the limb's weight.

    Parameters
    ----------
    session : Session
    model : Model
        The model the session is corrected with.

    Returns
    -------
    list of Message
    """
    if session.gravity_corrected is not False:
        return []
    gm = model.gravity_model
    mass = float(model.params.get("limb_mass_kg", 0.0) or 0.0) if gm else 0.0
    if gm == "table_in_reading" or (gm == "none" and mass > 0):
        return []
    size = ""
    if session.gravity_table is not None:
        size = (f" (up to {float(np.max(np.abs(np.asarray(session.gravity_table[1])))):.0f} "
                "N·m by the file's own table)")
    if gm in (None, "none"):
        hint = ("give `limb_mass_kg` and `limb_com_cm` (or `body_mass_kg`)"
                + (", or `gravity` table to remove the file's table" if size else ""))
        return [warning("correct.limb_weight_kept",
                        f"the file is not gravity-corrected and no limb mass was given: the "
                        f"limb's weight stays in the corrected torque{size}; {hint}",
                        value=gm)]
    return [warning("correct.limb_weight_kept",
                    f"the file says its reading is not gravity-corrected, but gravity model "
                    f"{gm!r} assumes the ergometer removed the limb's weight: it stays in "
                    f"the corrected torque{size}", value=gm)]


__all__ = ["GRAVITY_MODELS", "gravity_for", "gravity_warnings"]
