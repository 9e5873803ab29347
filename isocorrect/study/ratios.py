"""Strength ratios a clinician reads, raw and corrected, with their bounds.

- conventional H:Q: flexor concentric / extensor concentric peak, same side and speed;
- functional H:Q: flexor eccentric / extensor concentric peak, same side and speed;
- side-to-side: limb symmetry index LSI = involved / uninvolved peak (%), and the
  deficit 100 − LSI (%), per speed, muscle group and contraction.

Each ratio pairs the peaks of one test session (:func:`session_of`): an H:Q the
flexor and extensor peaks of one side's session (same test date and time, or the
same session key), the side-to-side ratios the two sides' sessions of one test day
(:func:`day_of`). Files without a test date or key pair only with each other, among
the files given together, and their rows say so (:data:`UNDATED_NOTE`); files of
two days never pair.

Bounds are first order on the ratio of two independent peaks,
(σ_r / r)² = (σ_a / a)² + (σ_b / b)²: exact in that order for a left and a right
set-up, which have their own calibrations; for two peaks of one set-up (an H:Q)
the offset moves both the same way, so independence overstates the spread, and
where both peaks come from one file the file's own bounds, which include that
correlation, are used instead. Each ratio says whether the correction changes the
clinical call against its threshold. See docs/summarize.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

from isocorrect.messages import note
from isocorrect.study.peaks import FilePeaks, Peak, z_of

#: Measures, in the order tables list them.
MEASURES = ("hq_conventional", "hq_functional", "lsi", "deficit")

#: A ratio row's note where its files give no test date (nor a session key).
UNDATED_NOTE = note("outcomes.undated_pairing",
                    "no test date: paired only within the files given together")


def day_of(f: FilePeaks) -> tuple:
    """The test day of a file: (test date, session key); (None, None) when undated."""
    return (f.session.get("test_date"), f.session.get("key"))


def session_of(f: FilePeaks) -> tuple:
    """The test session of a file: its day and time of day (None where not stated)."""
    return (*day_of(f), f.session.get("test_time"))


def _groups(files: Iterable[FilePeaks], key) -> dict[tuple, list[FilePeaks]]:
    """Files by ``key(f)``, in the order first met."""
    out: dict[tuple, list[FilePeaks]] = {}
    for f in files:
        out.setdefault(key(f), []).append(f)
    return out


def _when(day: tuple, time: str | None = None, *, two_files: bool = True) -> dict[str, Any]:
    """The row fields that say which day (and session) a ratio is of; the undated note where
    its two peaks are of two undated files (one file's own ratio pairs nothing)."""
    info: dict[str, Any] = {"test_date": day[0], "session_key": day[1], "test_time": time}
    if day == (None, None) and two_files:
        info["note"] = UNDATED_NOTE
    return info


def _day_text(f: FilePeaks) -> str:
    """A file's test day as a note names it."""
    date, key = day_of(f)
    return " ".join(x for x in (date, f"session {key}" if key else None) if x) or "undated"


def _notes(*notes: str | None) -> str | None:
    """Notes joined with '; ' (None when there is none)."""
    text = "; ".join(n for n in notes if n)
    return text or None


@dataclass(frozen=True)
class Thresholds:
    """Where a ratio changes the clinical call.

    Attributes
    ----------
    deficit_pct : float
        A side-to-side deficit above this is a deficit (default 10 %; an LSI
        below 100 − this).
    hq_conventional : float
        A conventional H:Q below this is low (default 0.6).
    hq_functional : float
        A functional H:Q below this is low (default 1.0).
    """

    deficit_pct: float = 10.0
    hq_conventional: float = 0.6
    hq_functional: float = 1.0


def ratio_with_bounds(a: float, sd_a: float, b: float, sd_b: float,
                      z: float = 1.959963984540054) -> tuple[float, float, float, float]:
    """a / b with first-order bounds, a and b independent.

    Parameters
    ----------
    a, sd_a : float
        Numerator and its standard uncertainty.
    b, sd_b : float
        Denominator and its standard uncertainty.
    z : float
        Normal quantile of the bounds (1.96: 95 %).

    Returns
    -------
    (ratio, sd, lo, hi) : tuple of float
        NaN bounds where an SD is unknown; all NaN when b is not positive.
    """
    if not (b > 0) or not math.isfinite(a):
        return (math.nan,) * 4
    r = a / b
    rel = math.hypot(sd_a / a if a else math.inf, sd_b / b)
    sd = abs(r) * rel
    return r, sd, r - z * sd, r + z * sd


def _call(measure: str, value: float, th: Thresholds) -> str:
    if not math.isfinite(value):
        return ""
    if measure == "hq_conventional":
        return "low" if value < th.hq_conventional else "normal"
    if measure == "hq_functional":
        return "low" if value < th.hq_functional else "normal"
    if measure == "lsi":
        return "deficit" if value < 100.0 - th.deficit_pct else "symmetric"
    return "deficit" if value > th.deficit_pct else "symmetric"


def threshold_of(measure: str, th: Thresholds) -> float:
    """The threshold a measure is judged against (LSI: 100 − the deficit's)."""
    return {"hq_conventional": th.hq_conventional, "hq_functional": th.hq_functional,
            "lsi": 100.0 - th.deficit_pct, "deficit": th.deficit_pct}[measure]


def variation_rel(a: Peak, b: Peak) -> float:
    """Relative SD of a ratio of two peaks from the patient's own variation between
    repetitions: √(CV_a² + CV_b²) / 100 (NaN where either CV is not known)."""
    return math.hypot(a.cv_pct, b.cv_pct) / 100.0


def variation_call(measure: str, value: float, sd: float, th: Thresholds) -> str | None:
    """Whether the corrected value's side of the threshold exceeds what the patient's own
    variation between repetitions explains: ``beyond`` when |value − threshold| > 1.96 SD
    (the call holds against the patient's variation), ``within`` otherwise, None where the
    variation is not known."""
    if not (math.isfinite(sd) and math.isfinite(value)):
        return None
    return "beyond" if abs(value - threshold_of(measure, th)) > 1.959963984540054 * sd \
        else "within"


def _row(measure: str, raw: tuple, cor: tuple, th: Thresholds, *, var_sd: float = math.nan,
         **info: Any) -> dict[str, Any]:
    """One ratio row: values, bounds, calls, whether the correction changed the call, and the
    call against the patient's variation between repetitions (``var_sd``: the SD that
    variation gives the value, in its units)."""
    thr = threshold_of(measure, th)
    call_raw, call_cor = _call(measure, raw[0], th), _call(measure, cor[0], th)
    lo, hi = cor[2], cor[3]
    row = {"measure": measure, **info,
           "raw": raw[0], "raw_lo": raw[2], "raw_hi": raw[3],
           "corrected": cor[0], "corrected_lo": lo, "corrected_hi": hi,
           "threshold": thr, "call_raw": call_raw, "call_corrected": call_cor,
           "call_changed": bool(call_raw and call_cor and call_raw != call_cor),
           "bounds_straddle": bool(math.isfinite(lo) and math.isfinite(hi) and lo < thr < hi),
           "variation_sd": var_sd if math.isfinite(var_sd) else None,
           "call_vs_variation": variation_call(measure, cor[0], var_sd, th)}
    return row


def _scale(t: tuple, k: float, offset: float = 0.0) -> tuple:
    """(r, sd, lo, hi) → offset + k·(r, ...) (k < 0 swaps the bounds)."""
    r, sd, lo, hi = t
    a, b = offset + k * lo, offset + k * hi
    return offset + k * r, abs(k) * sd, min(a, b), max(a, b)


def _within_bounds(f: FilePeaks, num: Peak, den: Peak) -> tuple | None:
    """The file's own ratio bounds for cw/ccw at this speed and these phases, if any."""
    if num.direction != "cw" or den.direction != "ccw":
        return None
    for r in f.within:
        if (r.get("speed_dps") == num.speed_dps and r.get("cw_phase") == num.contraction
                and r.get("ccw_phase") == den.contraction):
            lo, hi, v = r.get("lo"), r.get("hi"), r.get("ratio_cw_ccw")
            if None in (lo, hi, v) or not math.isfinite(v) or \
                    abs(v - num.corrected_nm / den.corrected_nm) > 1e-6 * max(1.0, abs(v)):
                return None  # not the same two peaks
            z = z_of(f.level)
            return v, 0.5 * (hi - lo) / z, lo, hi
    return None


def _pair(fa: FilePeaks, a: Peak, fb: FilePeaks, b: Peak) -> tuple[tuple, tuple]:
    """Raw and corrected (r, sd, lo, hi) of a/b; one file's correlated bounds when it has them."""
    z = z_of(min(fa.level, fb.level))
    raw = ratio_with_bounds(a.raw_nm, a.raw_sd_nm, b.raw_nm, b.raw_sd_nm, z)
    cor = _within_bounds(fa, a, b) if fa is fb else None
    if cor is None:
        cor = ratio_with_bounds(a.corrected_nm, a.corrected_sd_nm, b.corrected_nm,
                                b.corrected_sd_nm, z)
    return raw, cor


def _best(files: Iterable[FilePeaks], speed: float, muscle: str, contraction: str):
    """The file and peak with the largest corrected peak for this speed/muscle/contraction."""
    best = None
    for f in files:
        for p in f.peaks:
            if (p.speed_dps, p.muscle, p.contraction) == (speed, muscle, contraction):
                if best is None or p.corrected_nm > best[1].corrected_nm:
                    best = (f, p)
    return best


def hq_ratios(files: list[FilePeaks], th: Thresholds = Thresholds()) -> list[dict[str, Any]]:
    """Conventional and functional H:Q per side, test session and speed (knee files only).

    Both peaks of an H:Q come from one side's session (:func:`session_of`): a file
    whose session has both peaks gets its own H:Q, whatever the other sessions hold.

    Parameters
    ----------
    files : list of FilePeaks
        The files of one subject.
    th : Thresholds

    Returns
    -------
    list of dict
        Rows as described in docs/summarize.md (``measure``, ``side``,
        ``speed_dps``, raw and corrected values and bounds, calls).
    """
    out = []
    knees = [f for f in files if f.joint == "knee"]
    sessions = _groups(knees, lambda f: (f.side or "", *session_of(f)))
    for (side, *when), group in sorted(sessions.items(), key=lambda kv: str(kv[0])):
        speeds = sorted({p.speed_dps for f in group for p in f.peaks})
        for speed in speeds:
            q = _best(group, speed, "extensor", "con")
            for measure, h_kind in (("hq_conventional", "con"), ("hq_functional", "ecc")):
                h = _best(group, speed, "flexor", h_kind)
                if q is None or h is None:
                    continue
                raw, cor = _pair(h[0], h[1], q[0], q[1])
                out.append(_row(measure, raw, cor, th, var_sd=cor[0] * variation_rel(h[1], q[1]),
                                side=side or None, speed_dps=speed,
                                muscle="flexor/extensor", contraction=f"{h_kind}/con",
                                numerator=h[0].source, denominator=q[0].source,
                                involved=None, **_when(tuple(when[:2]), when[2],
                                                       two_files=h[0] is not q[0])))
    return out


def side_to_side(involved: tuple[FilePeaks, Peak], uninvolved: tuple[FilePeaks, Peak],
                 th: Thresholds = Thresholds()) -> list[dict[str, Any]]:
    """LSI and deficit (%) of two peaks, from two set-ups with their own calibrations.

    Parameters
    ----------
    involved, uninvolved : (FilePeaks, Peak)
        The peaks compared (any speeds: the rows say both).
    th : Thresholds

    Returns
    -------
    list of dict
        The ``lsi`` row and the ``deficit`` row.
    """
    (fa, a), (fb, b) = involved, uninvolved
    raw, cor = _pair(fa, a, fb, b)
    info = dict(side=fa.side, involved=fa.side, speed_dps=a.speed_dps, muscle=a.muscle,
                contraction=a.contraction, numerator=fa.source, denominator=fb.source)
    if day_of(fa) == day_of(fb):
        info |= _when(day_of(fa))
        info.pop("test_time")
    else:  # called on two chosen peaks: :func:`symmetry` never pairs two days
        info["note"] = f"test days differ: {_day_text(fa)} vs {_day_text(fb)}"
    speeds = f"speeds differ: {a.speed_dps:g} vs {b.speed_dps:g} °/s" \
        if b.speed_dps != a.speed_dps else None
    info["note"] = _notes(info.get("note"), speeds)
    var_sd = 100.0 * cor[0] * variation_rel(a, b)  # the same SD for the LSI and the deficit
    return [_row("lsi", _scale(raw, 100.0), _scale(cor, 100.0), th, var_sd=var_sd, **info),
            _row("deficit", _scale(raw, -100.0, 100.0), _scale(cor, -100.0, 100.0), th,
                 var_sd=var_sd, **info)]


def symmetry(files: list[FilePeaks], th: Thresholds = Thresholds(),
             involved: str | None = None) -> list[dict[str, Any]]:
    """Side-to-side LSI and deficit per speed, muscle group and contraction.

    Parameters
    ----------
    files : list of FilePeaks
        The files of one subject (both sides). Only the two sides' files of one
        test day are compared (:func:`day_of`).
    th : Thresholds
    involved : str, optional
        ``left`` or ``right``; default: in each pair, the side with the lower
        corrected peak (the raw values use the same orientation, so a raw LSI
        above 100 % means the raw data call the other side weaker).

    Returns
    -------
    list of dict
    """
    out = []
    for _, day in sorted(_groups(files, day_of).items(), key=lambda kv: str(kv[0])):
        left = [f for f in day if f.side == "left"]
        right = [f for f in day if f.side == "right"]
        keys = sorted({(p.speed_dps, p.muscle, p.contraction) for f in day for p in f.peaks})
        for key in keys:
            a, b = _best(left, *key), _best(right, *key)
            if a is None or b is None:
                continue
            inv = involved or ("left" if a[1].corrected_nm <= b[1].corrected_nm else "right")
            pair = (a, b) if inv == "left" else (b, a)
            out.extend(side_to_side(*pair, th=th))
    return out


def subject_ratios(files: list[FilePeaks], th: Thresholds = Thresholds(),
                   involved: str | None = None) -> list[dict[str, Any]]:
    """Every ratio of one subject's files: H:Q per side and speed, then side-to-side.

    Parameters
    ----------
    files : list of FilePeaks
    th : Thresholds
    involved : str, optional
        See :func:`symmetry`.

    Returns
    -------
    list of dict
        Each with ``subject`` (the files' tag) added.
    """
    rows = hq_ratios(files, th) + symmetry(files, th, involved)
    subject = next((f.subject for f in files if f.subject), None)
    return [{"subject": subject, **r} for r in rows]


def call_changes(rows: list[dict[str, Any]]) -> list[str]:
    """One sentence per ratio whose clinical call the correction changes."""
    out = []
    for r in rows:
        if r.get("call_changed"):
            what = r["measure"].replace("_", " ").replace("hq", "H:Q")
            where = " ".join(str(x) for x in (r.get("side"), r.get("muscle"),
                                               r.get("contraction")) if x)
            out.append(f"{what} ({where}, {r['speed_dps']:g} °/s): raw {r['raw']:.3g} is "
                       f"'{r['call_raw']}', corrected {r['corrected']:.3g} is "
                       f"'{r['call_corrected']}' (threshold {r['threshold']:g})")
    return out


__all__ = ["Thresholds", "MEASURES", "UNDATED_NOTE", "day_of", "session_of", "ratio_with_bounds",
           "hq_ratios", "side_to_side", "variation_rel", "variation_call",
           "symmetry", "subject_ratios", "call_changes", "threshold_of"]
