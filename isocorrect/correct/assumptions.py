"""Assumptions a correction rests on, and its outcomes under the alternative.

Some corrections rest on what a file does not confirm. Each such assumption is a
warning on every file it touches (its code below), and has an alternative that a
clinician can weigh against it:

============================================  =====================================================
warning code                                  alternative (:func:`alternatives_for`)
============================================  =====================================================
``correct.gravity_table_unconfirmed``         the table not used: ``gravity`` none (the limb's
                                              weight added back from its mass where one is given;
                                              without one it stays in the torque, as raw)
``correct.gravity_assumed_removed``           the ergometer did not remove the limb's weight:
                                              ``gravity`` none with the limb (needs a limb mass:
                                              without one both models give C = R/V)
``correct.limb_from_table``                   the table's limb mass 20 % lighter, and 20 % heavier
                                              (± 2 of the table's default 10 % SDs); where only
                                              the centre of mass is the table's, it ± 10 %
============================================  =====================================================

:func:`correct_alternatives` re-runs the correction of one file under each alternative
its warnings call for; :func:`ratio_alternatives` recomputes a subject's ratios with one
file's outcomes replaced by each alternative's and attaches to every ratio row the file
enters the alternative value and clinical call (``row["alternatives"]``);
:func:`assumption_calls` words the rows whose call the assumption decides. The report
(:mod:`isocorrect.report`) only renders them. See docs/messages.md and docs/report.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from isocorrect.correct.pipeline import correct_file
from isocorrect.correct.settings import ApplySettings

#: Share by which the limb alternatives move the table's mass (2 × its default 10 % SD) ...
LIMB_MASS_ALTERNATIVE_SHARE = 0.20
#: ... or, where only the centre of mass is the table's, that distance (2 × its 5 % SD).
LIMB_COM_ALTERNATIVE_SHARE = 0.10


@dataclass(frozen=True)
class Alternative:
    """One alternative to an assumption a correction made.

    Attributes
    ----------
    code : str
        The code of the warning that states the assumption.
    label : str
        What the alternative does, worded to follow a value ("without removing the
        unconfirmed left-side table").
    settings : ApplySettings
        The settings that correct under the alternative.
    """

    code: str
    label: str
    settings: ApplySettings


def _has_limb(settings: ApplySettings) -> bool:
    return float(settings.params.get("limb_mass_kg", 0.0) or 0.0) > 0


def _without_table(settings: ApplySettings) -> list[Alternative]:
    label = "without removing the unconfirmed left-side table" + (
        " (the limb's weight from its mass instead)" if _has_limb(settings) else "")
    return [Alternative("correct.gravity_table_unconfirmed", label,
                        dataclasses.replace(settings, gravity="none"))]


def _weight_not_removed(settings: ApplySettings) -> list[Alternative]:
    if not _has_limb(settings):
        return []  # without a limb, `none` and `perfect` both give C = R/V
    return [Alternative("correct.gravity_assumed_removed",
                        "if the ergometer did not remove the limb's weight",
                        dataclasses.replace(settings, gravity="none"))]


def _limb_mass_moved(settings: ApplySettings) -> list[Alternative]:
    if not _has_limb(settings):
        return []
    if "limb_mass_kg" in settings.limb_from_table:
        key, share, what, unit, scale = ("limb_mass_kg", LIMB_MASS_ALTERNATIVE_SHARE, "limb",
                                         "kg", 1.0)
    elif "limb_com_m" in settings.limb_from_table and "limb_com_m" in settings.params:
        key, share, what, unit, scale = ("limb_com_m", LIMB_COM_ALTERNATIVE_SHARE,
                                         "centre of mass", "cm", 100.0)
    else:
        return []
    out = []
    x = float(settings.params[key])
    words = (("lighter", "heavier") if key == "limb_mass_kg" else ("nearer the joint",
                                                                   "farther out"))
    for f, word in zip((1.0 - share, 1.0 + share), words):
        params = dict(settings.params, **{key: f * x})
        out.append(Alternative("correct.limb_from_table",
                               f"with a {what} {share:.0%} {word} than the table's "
                               f"({f * x * scale:.2f} {unit})",
                               dataclasses.replace(settings, params=params)))
    return out


#: Warning code → the alternatives it calls for (see the module docstring).
ASSUMPTIONS: dict[str, Callable[[ApplySettings], list[Alternative]]] = {
    "correct.gravity_table_unconfirmed": _without_table,
    "correct.gravity_assumed_removed": _weight_not_removed,
    "correct.limb_from_table": _limb_mass_moved,
}


def assumption_codes(warnings: Sequence) -> list[str]:
    """The codes among ``warnings`` that state an assumption with an alternative
    (:data:`ASSUMPTIONS`), each once, in the order they come."""
    out: list[str] = []
    for w in warnings or ():
        code = getattr(w, "code", None)
        if code in ASSUMPTIONS and code not in out:
            out.append(code)
    return out


def alternatives_for(settings: ApplySettings, warnings: Sequence) -> list[Alternative]:
    """The alternatives a file's warnings call for.

    Parameters
    ----------
    settings : ApplySettings
        The settings the file was corrected with.
    warnings : sequence of Message
        The file's warnings (``CorrectionResult.summary["warnings"]``).

    Returns
    -------
    list of Alternative
        None where no warning states such an assumption, or where its alternative would
        correct the same way (``gravity_assumed_removed`` without a limb).
    """
    return [a for code in assumption_codes(warnings) for a in ASSUMPTIONS[code](settings)]


def correct_alternatives(path, settings: ApplySettings, warnings: Sequence,
                         correct: Callable | None = None) -> list[tuple[Alternative, Any]]:
    """Correct ``path`` again under each alternative its warnings call for.

    Parameters
    ----------
    path : path
    settings : ApplySettings
    warnings : sequence of Message
        The warnings of the file's correction with ``settings``.
    correct : callable, optional
        ``correct(path, settings) -> CorrectionResult`` (default
        :func:`isocorrect.correct.correct_file`).

    Returns
    -------
    list of (Alternative, CorrectionResult)

    Raises
    ------
    InputError, ParameterError
        As the correction (an alternative that cannot be corrected is an error: it would
        leave a call unweighed).
    """
    correct = correct_file if correct is None else correct
    return [(alt, correct(path, alt.settings)) for alt in alternatives_for(settings, warnings)]


def _key(r: dict[str, Any]) -> tuple:
    """A ratio row's identity: measure, side, speed, muscle, contraction and the session or
    day it pairs (two test days give two rows of one measure)."""
    return (r.get("measure"), r.get("side"), r.get("speed_dps"), r.get("muscle"),
            r.get("contraction"), r.get("test_date"), r.get("test_time"), r.get("session_key"))


def ratio_alternatives(rows: list[dict[str, Any]], files: list, alternatives: dict,
                       ratios: Callable[..., list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Attach to each ratio row its values under each alternative of the files it uses.

    Parameters
    ----------
    rows : list of dict
        The subject's ratio rows (:func:`isocorrect.study.ratios.subject_ratios`), each
        with ``numerator``, ``denominator`` (file names), ``corrected``, ``call_corrected``.
    files : list of FilePeaks
        The subject's files, as the rows were computed from.
    alternatives : dict
        File name (``FilePeaks.source``) → list of (Alternative, FilePeaks): the file's
        peaks under each alternative.
    ratios : callable
        ``ratios(files, involved) -> rows``: the rows recomputed from other peaks
        (``involved`` the row's involved side, None for an H:Q), with the same thresholds.

    Returns
    -------
    list of dict
        The rows, each with ``alternatives``: a list of dicts ``code``, ``label``,
        ``file`` (the file whose assumption it is), ``corrected``, ``call_corrected`` and
        ``call_changed`` (the call under the alternative differs from the row's);
        empty where no file the row uses rests on an assumption. A row the alternative
        cannot form (a peak no longer found) is left out of that alternative.
    """
    out = [dict(r, alternatives=[]) for r in rows]
    for src, alts in alternatives.items():
        for alt, peaks in alts:
            others = [peaks if f.source == src else f for f in files]
            cache: dict = {}
            for r in out:
                if src not in (r.get("numerator"), r.get("denominator")):
                    continue
                inv = r.get("involved")
                if inv not in cache:
                    cache[inv] = {_key(x): x for x in ratios(others, inv)}
                a = cache[inv].get(_key(r))
                if a is None:
                    continue
                r["alternatives"].append({
                    "code": alt.code, "label": alt.label, "file": src,
                    "corrected": a.get("corrected"), "call_corrected": a.get("call_corrected"),
                    "call_changed": bool(a.get("call_corrected") and r.get("call_corrected")
                                         and a["call_corrected"] != r["call_corrected"])})
    return out


def _fmt(measure: str, x) -> str:
    if x is None or not math.isfinite(float(x)):
        return "–"
    return f"{float(x):.3f}" if str(measure).startswith("hq") else f"{float(x):.1f}"


def assumption_calls(rows: list[dict[str, Any]], names: dict[str, str] | None = None
                     ) -> list[str]:
    """One sentence per ratio whose clinical call an assumption decides.

    "H:Q conventional (left flexor/extensor con/con, 60 °/s): 0.588 (low); without
    removing the unconfirmed left-side table: 0.670 (normal)".

    Parameters
    ----------
    rows : list of dict
        Rows with ``alternatives`` (:func:`ratio_alternatives`).
    names : dict, optional
        Measure → the name to print (default: the measure's key, worded).

    Returns
    -------
    list of str
    """
    out = []
    for r in rows:
        changed = [a for a in r.get("alternatives", []) if a["call_changed"]]
        if not changed:
            continue
        m = r["measure"]
        name = (names or {}).get(m, m.replace("_", " ").replace("hq", "H:Q"))
        where = " ".join(str(x) for x in (r.get("side"), r.get("muscle"), r.get("contraction"))
                         if x)
        text = (f"{name} ({where}, {r['speed_dps']:g} °/s): {_fmt(m, r['corrected'])} "
                f"({r['call_corrected']})")
        text += "".join(f"; {a['label']}: {_fmt(m, a['corrected'])} ({a['call_corrected']})"
                        for a in changed)
        out.append(text)
    return out


__all__ = ["Alternative", "ASSUMPTIONS", "LIMB_MASS_ALTERNATIVE_SHARE",
           "LIMB_COM_ALTERNATIVE_SHARE", "assumption_codes",
           "alternatives_for", "correct_alternatives", "ratio_alternatives",
           "assumption_calls"]
