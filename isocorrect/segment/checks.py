"""Cross-checks of a segmentation against what the file itself states.

The repetitions found are compared with the counts the file states (a Cybex/HUMAC file
name, a CON-TREX protocol's termination value, the vendor's movement markers), and the
file's largest |torque| is looked for inside the scored movements. See
docs/segmentation.md (cross-checks).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from isocorrect.messages import Message, warning

#: Where a stated count comes from, in the words of the warning.
_STATED = (("repetitions_in_name", "the file name"),
           ("termination_repetitions", "the protocol's termination value"),
           ("repetitions", "the file's movement markers"))


def _as_count(value: Any) -> int | None:
    """A positive whole count, or None."""
    try:
        v = int(value)
    except (TypeError, ValueError):
        return None
    return v if v > 0 and float(value) == v else None


def stated_counts(metadata: dict[str, Any]) -> dict[str, int]:
    """The repetition counts the file states, by source (only those it states).

    Parameters
    ----------
    metadata : dict
        ``Session.metadata``: ``repetitions_in_name`` (Cybex/HUMAC file name),
        ``termination_repetitions`` (CON-TREX ``termination val`` of a repetition
        protocol), ``repetitions`` (vendor markers).

    Returns
    -------
    dict
        Source (words) → count.
    """
    out: dict[str, int] = {}
    for key, words in _STATED:
        v = _as_count(metadata.get(key))
        if v is not None:
            out[words] = v
    return out


def count_warnings(found: int, what: str, stated: dict[str, int]) -> list[Message]:
    """One warning per stated count that differs from the count found, with both numbers
    (code ``segment.count_differs``, its value the count found)."""
    return [warning("segment.count_differs",
                    f"{found} {what} found, but {source} states {count}: check the movements "
                    "(per-sample phases) before using the per-repetition outcomes", value=found)
            for source, count in stated.items() if count != found]


#: The largest |torque| outside the movements must exceed the largest inside by this fraction
#: of it (and by 3 noise SD) to be said: an edge sample of a flat plateau is not a finding.
OUTSIDE_MARGIN = 0.01


def largest_torque_check(t: np.ndarray, c: np.ndarray, movement: np.ndarray,
                         noise_nm: float = 0.0) -> dict[str, Any]:
    """Where the file's largest |torque| lies against the scored movements.

    Parameters
    ----------
    t, c : ndarray
        Sample times (s) and torque (N·m): the file's own reading.
    movement : ndarray of int
        Movement number per sample (0 outside).
    noise_nm : float
        Sensor-noise SD, N·m: a largest value within 3 SD (or :data:`OUTSIDE_MARGIN`)
        of the largest inside is not said to lie outside.

    Returns
    -------
    dict
        ``largest_nm``, ``largest_time_s``, ``largest_in_movements_nm`` (NaN if none),
        ``outside`` (True when the largest lies outside every movement).
    """
    if c.size == 0:
        return {"largest_nm": float("nan"), "largest_time_s": float("nan"),
                "largest_in_movements_nm": float("nan"), "outside": False}
    a = np.abs(c)
    i = int(np.argmax(a))
    inside = movement > 0
    best_in = float(np.max(a[inside])) if np.any(inside) else float("nan")
    margin = max(3.0 * float(noise_nm), OUTSIDE_MARGIN * best_in) if np.isfinite(best_in) else 0
    outside = bool(movement[i] == 0 and (not np.isfinite(best_in) or a[i] > best_in + margin))
    return {"largest_nm": float(a[i]), "largest_time_s": float(t[i]),
            "largest_in_movements_nm": best_in, "outside": outside and bool(np.any(inside))}


def cross_checks(t: np.ndarray, c: np.ndarray, movement: np.ndarray, found: int, what: str,
                 metadata: dict[str, Any], noise_nm: float = 0.0
                 ) -> tuple[dict[str, Any], list[Message]]:
    """The cross-checks and their warnings.

    Parameters
    ----------
    t, c, movement : ndarray
        As :func:`largest_torque_check`.
    found : int
        Repetitions (or isometric contractions) found.
    what : str
        ``repetitions`` or ``isometric contractions``.
    metadata : dict
        As :func:`stated_counts`.
    noise_nm : float
        As :func:`largest_torque_check`.

    Returns
    -------
    (checks, warnings) : dict, list of Message
    """
    stated = stated_counts(metadata)
    warnings = count_warnings(found, what, stated)
    big = largest_torque_check(t, c, movement, noise_nm)
    if big["outside"]:
        warnings.append(warning(
            "segment.largest_torque_outside",
            f"the largest |torque| ({big['largest_nm']:.1f} N·m at {big['largest_time_s']:.2f} s)"
            f" lies outside every scored movement (largest inside: "
            f"{big['largest_in_movements_nm']:.1f} N·m): check the movements around that time",
            value=big["largest_nm"]))
    return {"found": found, "counted": what, "stated": stated, **big}, warnings
