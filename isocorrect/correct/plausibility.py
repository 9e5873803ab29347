"""Warnings for parameter values outside their plausible range, in the units they were typed.

A value typed in the wrong unit (metres into a cm option) is the usual cause; the
warning names the value, the plausible range from the effect catalogue and where the
value came from.
"""

from __future__ import annotations

import math

from isocorrect.messages import Message, warning

#: Parameters with a keyword of their own in
#: :func:`~isocorrect.correct.settings.settings_from_values`: name → (keyword, factor to the
#: keyword's unit, the keyword's unit). Every other effect parameter is one of its ``params``.
PARAMETER_OPTIONS = {
    "arm_length_m": ("arm_length_cm", 100.0, "cm"),
    "limb_mass_kg": ("limb_mass_kg", 1.0, "kg"),
    "limb_com_m": ("limb_com_cm", 100.0, "cm"),
    "weigh_angle_deg": ("weigh_angle_deg", 1.0, "deg"),
}


def _range_text(lo: float, hi: float, unit: str) -> str:
    u = "" if unit in ("1", "") else f" {unit}"
    if not math.isfinite(lo):
        return f"at most {hi:g}{u}"
    if not math.isfinite(hi):
        return f"at least {lo:g}{u}"
    return f"{lo:g}–{hi:g}{u}"


def plausibility_warnings(model, names,
                          sources: dict[str, str] | None = None) -> list[Message]:
    """One warning per parameter the user gave that lies outside its plausible range.

    The values are used as given (only E ≥ 1 and the other hard bounds are
    errors); each warning names the value, its unit, the plausible range from
    the effect catalogue (:meth:`Model.implausible`) and the keyword of
    :func:`~isocorrect.correct.settings.settings_from_values` the value came from, in
    backticks and in that keyword's unit, so that a value typed in the wrong unit
    (metres into a cm keyword) is seen at once; the command line names its option.

    Parameters
    ----------
    model : Model
        The model the session is corrected with.
    names : iterable of str
        The parameters the user gave (those not in ``model`` are skipped).
    sources : dict, optional
        Parameter name → how it was given (:attr:`ApplySettings.sources`);
        without an entry, the parameter's own keyword is named.

    Returns
    -------
    list of Message
        Code ``correct.implausible_value``, ``value`` the value in SI.
    """
    sources = sources or {}
    out = []
    specs = model.parameter_specs()
    for bad in model.implausible([n for n in names if n in specs]):
        n, v, (lo, hi) = bad.name, bad.value, bad.plausible
        src = sources.get(n)
        if n == "E":
            how = src or f"E = {v:g}"
            hint = ("check the units (cm)" if src and "`offset_cm`" in src else
                    "E is the fraction d/l_e (0.05 for 2 cm on a 40 cm arm), not a percentage"
                    if src and src.startswith("`E`") else "check where the offset came from")
            out.append(warning("correct.implausible_value", f"{how} gives E = {v:.3g}, outside the plausible "
                       f"{_range_text(lo, hi, '1')} (relative offset d/l_e): {hint}; the "
                       "value is used as given", value=v))
            continue
        if src:
            unit = "" if bad.unit in ("1", "") else f" {bad.unit}"
            out.append(warning("correct.implausible_value", f"{n} = {v:.3g}{unit} (from {src}) is outside the plausible "
                       f"{_range_text(lo, hi, bad.unit)} ({bad.description}); the value "
                       "is used as given", value=v))
            continue
        opt = PARAMETER_OPTIONS.get(n)
        if opt is not None:
            key, k, unit = opt
            out.append(warning("correct.implausible_value", f"`{key}` {v * k:g} is outside the plausible "
                       f"{_range_text(lo * k, hi * k, unit)} ({bad.description}): check the "
                       f"units ({unit}); the value is used as given", value=v))
        else:
            check = ("check the value (dimensionless)" if bad.unit in ("1", "")
                     else f"check the units ({bad.unit})")
            out.append(warning("correct.implausible_value", f"`{n}`={v:g} is outside the plausible "
                       f"{_range_text(lo, hi, bad.unit)} ({bad.description}): {check}; "
                       "the value is used as given", value=v))
    return out



__all__ = ["plausibility_warnings", "PARAMETER_OPTIONS"]
