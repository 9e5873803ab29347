"""Which ergometer gravity model a file implies, and why.

R is the file's reading, M the torque on the arm. The ergometer may have removed the
limb's weight (a perfect weighing, a weighing at one angle, its own per-degree table)
or not; a file says so or does not. :func:`gravity_for` decides the model for one
session from what the user asked and what the file says, with the notes and warnings
that explain it; :func:`gravity_warnings` says when the weight stays in the corrected
torque. A model that rests on what a file does not confirm is warned on every file it
touches: the weight taken as removed where the file does not say
(``correct.gravity_assumed_removed``), a table applied where the file does not say
(``correct.gravity_table_assumed_applied``) and a table whose mapping to the arm's angle
is not confirmed (``correct.gravity_table_unconfirmed``: the left-side CON-TREX rule,
:func:`table_unconfirmed`); :mod:`isocorrect.correct.assumptions` recomputes the outcomes
without each. See ``docs/physics.md`` (gravity) and ``docs/formats.md`` (the gravity table).
"""

from __future__ import annotations

import numpy as np

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.readers.contrex import LEFT_RULE
from isocorrect.messages import Message, note, warning

#: The ergometer gravity models a correction accepts (see :func:`gravity_for`).
GRAVITY_MODELS = ("none", "perfect", "weigh", "table", "table_in_reading")

#: Mappings of a machine's gravity table to the arm angle that no check on real data has
#: confirmed, with why (docs/formats.md, the CON-TREX gravity table): the left-side rule
#: rests on the sign of the table on one left file; the one left passive trial does not
#: bear it out.
UNCONFIRMED_TABLE_RULES = {
    LEFT_RULE: "the left-side CON-TREX mapping of the machine's gravity table is not "
               "confirmed (the one left passive trial does not bear it out)",
}


def table_unconfirmed(session) -> str | None:
    """Why the mapping of ``session``'s gravity table is not confirmed, or None.

    The mapping is the candidate (``Session.gravity_table_candidates``) the reader chose
    as ``Session.gravity_table``; it is unconfirmed when it is one of
    :data:`UNCONFIRMED_TABLE_RULES`.

    Parameters
    ----------
    session : Session

    Returns
    -------
    str or None
    """
    table = getattr(session, "gravity_table", None)
    cands = getattr(session, "gravity_table_candidates", None) or {}
    if table is None:
        return None
    rule = next((k for k, v in cands.items() if v is table), None)
    if rule is None:  # a copy of the chosen table: by its values
        rule = next((k for k, v in cands.items()
                     if all(np.array_equal(np.asarray(a), np.asarray(b))
                            for a, b in zip(v, table))), None)
    return UNCONFIRMED_TABLE_RULES.get(rule)


def _unconfirmed_table(why: str, gravity: str) -> Message:
    """The warning that a correction uses a gravity table whose mapping is not confirmed."""
    what = ("removed from the reading" if gravity == "table_in_reading"
            else "taken as applied by the machine")
    return warning("correct.gravity_table_unconfirmed",
                   f"{why}; the table is {what} all the same: the corrected torque, and "
                   "every ratio it enters, rest on that mapping (`gravity` none with the "
                   "limb's mass and centre of mass does not use the table)", value=gravity)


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

    A table whose mapping is not confirmed (:func:`table_unconfirmed`) is used as asked,
    with the warning ``correct.gravity_table_unconfirmed``.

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
    why = table_unconfirmed(session) if gravity in ("table", "table_in_reading") else None
    if why:
        warns.append(_unconfirmed_table(why, gravity))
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


def confirmed_by_passive(warnings: list, evidence) -> list[Message]:
    """Drop ``correct.gravity_table_unconfirmed`` from ``warnings`` (in place) when the
    file's own passive movement confirms the mapping its table was used with
    (:func:`isocorrect.io.gravity_table.check_table`: verdict ``rule confirmed``).

    Parameters
    ----------
    warnings : list of Message
    evidence : TableEvidence or None

    Returns
    -------
    list of Message
        The note ``correct.gravity_table_confirmed`` when a warning was dropped, else none.
    """
    if evidence is None or evidence.verdict != "rule confirmed":
        return []
    code = "correct.gravity_table_unconfirmed"
    kept = [w for w in warnings if getattr(w, "code", None) != code]
    if len(kept) == len(warnings):
        return []
    warnings[:] = kept
    return [note("correct.gravity_table_confirmed",
                 f"the mapping of the gravity table ({evidence.rule}), not confirmed in "
                 f"general, fits this file's own passive movement ({evidence.n_passive} "
                 f"samples, RMS {evidence.rms_raw_nm:.1f} → "
                 f"{evidence.candidates[0].rms_after_nm:.1f} N·m): confirmed for this file",
                 value=evidence.rule)]


def limb_table_warnings(from_table, model) -> list[Message]:
    """The warning that the limb ``model`` corrects with is a table's population average.

    Parameters
    ----------
    from_table : sequence of str
        The limb's parameters an anthropometric table gave
        (:attr:`~isocorrect.correct.settings.ApplySettings.limb_from_table`).
    model : Model
        The model of one file: the warning only where it uses the limb (a gravity effect
        with a limb mass, and not the file's own table removed).

    Returns
    -------
    list of Message
        ``correct.limb_from_table`` (its value: the limb mass, kg), or none.
    """
    if not from_table or not getattr(model, "has_weight", False):
        return []
    if model.gravity_model == "table_in_reading":
        return []
    mass = float(model.params.get("limb_mass_kg", 0.0) or 0.0)
    if mass <= 0:
        return []
    what = " and ".join({"limb_mass_kg": "mass", "limb_com_m": "centre of mass"}[k]
                        for k in from_table)
    verb = "is" if len(from_table) == 1 else "are"
    return [warning("correct.limb_from_table",
                    f"the limb's {what} {verb} the anthropometric table's population "
                    f"average (limb mass {mass:.2f} kg), not this person's: the gravity term "
                    "rests on it; give `limb_mass_kg` and `limb_com_cm` measured to state "
                    "them", value=mass)]


__all__ = ["GRAVITY_MODELS", "UNCONFIRMED_TABLE_RULES", "confirmed_by_passive", "gravity_for",
           "gravity_warnings", "limb_table_warnings", "table_unconfirmed"]
