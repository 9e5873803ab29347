"""Which test session a file records: its date and time, protocol, side, joint, speeds, set.

Every reader puts what its file says in ``Session.metadata["session"]`` (:data:`SESSION`),
a dict with the keys :data:`IDENTITY_KEYS`, ``None`` where the file does not say:

- ``test_date``: ``YYYY-MM-DD`` (CON-TREX header ``date``; plain tables' ``# test_date:``);
- ``test_time``: ``HH:MM:SS``, 24 h (CON-TREX header ``time``, Cybex/HUMAC export name);
- ``protocol``: the protocol's name as the machine wrote it;
- ``side``, ``joint``: ``left``/``right``; ``knee``, ``ankle``...;
- ``speeds_dps``: the programmed speeds (°/s);
- ``set``: the set or trial number (Cybex/HUMAC export name);
- ``key``: a session key given by the user (``apply --session``) for files without a date.

Nothing personal goes here (no subject name): a test's date and time identify a session,
not a person. The ratios pair peaks by it (:mod:`isocorrect.study.ratios`).
"""

from __future__ import annotations

import re
from typing import Any, Iterable, Mapping

#: ``Session.metadata`` key of the session identity.
SESSION = "session"
#: The identity's keys, in the order records list them.
IDENTITY_KEYS = ("test_date", "test_time", "protocol", "side", "joint", "speeds_dps", "set",
                 "key")

_DMY = re.compile(r"^\s*(\d{1,2})[./-](\d{1,2})[./-](\d{4})\s*$")
_YMD = re.compile(r"^\s*(\d{4})-(\d{1,2})-(\d{1,2})\s*$")
_HMS = re.compile(r"^\s*(\d{1,2})[.:_](\d{2})(?:[.:_](\d{2}))?\s*(AM|PM)?\s*$", re.I)
#: A plain table's comment line naming one identity field: ``# test_date: 2025-08-21``.
_COMMENT = re.compile(r"^\s*#\s*(test_date|test_time|protocol|side|joint|set|session)"
                      r"\s*[:=]\s*(.*?)\s*$", re.I)


def parse_date(text: Any) -> str | None:
    """A test date as ``YYYY-MM-DD``: from ``dd.mm.yyyy``, ``dd/mm/yyyy`` or ``yyyy-mm-dd``.

    Returns None for anything else (and for impossible days such as 00.00.0000).
    """
    if text is None:
        return None
    s = str(text)
    m = _YMD.match(s)
    y, mo, d = (int(m[1]), int(m[2]), int(m[3])) if m else (None, None, None)
    if m is None:
        m = _DMY.match(s)
        if m is None:
            return None
        d, mo, y = int(m[1]), int(m[2]), int(m[3])
    if not (1 <= mo <= 12 and 1 <= d <= 31 and y > 1900):
        return None
    return f"{y:04d}-{mo:02d}-{d:02d}"


def parse_time(text: Any) -> str | None:
    """A time of day as ``HH:MM:SS`` (24 h): from ``16.30.31``, ``13:44:38``, ``10_38_18 AM``.

    Returns None for anything else.
    """
    if text is None:
        return None
    m = _HMS.match(str(text))
    if m is None:
        return None
    h, mi, s = int(m[1]), int(m[2]), int(m[3] or 0)
    if m[4]:
        if not 1 <= h <= 12:
            return None
        h = h % 12 + (12 if m[4].upper() == "PM" else 0)
    if not (h < 24 and mi < 60 and s < 60):
        return None
    return f"{h:02d}:{mi:02d}:{s:02d}"


def identity(**fields: Any) -> dict[str, Any]:
    """A session identity with every key of :data:`IDENTITY_KEYS` (None where not given).

    Parameters
    ----------
    **fields
        ``test_date`` and ``test_time`` are normalised (:func:`parse_date`,
        :func:`parse_time`), ``side`` lower case, ``speeds_dps`` a list of float,
        ``set`` an int.

    Raises
    ------
    TypeError
        A key that is not an identity key.
    """
    bad = set(fields) - set(IDENTITY_KEYS)
    if bad:
        raise TypeError(f"not a session identity key: {sorted(bad)[0]}")
    out: dict[str, Any] = {k: None for k in IDENTITY_KEYS}
    out["test_date"] = parse_date(fields.get("test_date"))
    out["test_time"] = parse_time(fields.get("test_time"))
    for k in ("protocol", "joint", "key"):
        v = fields.get(k)
        out[k] = str(v).strip() or None if v is not None else None
    side = fields.get("side")
    out["side"] = str(side).strip().lower() or None if side else None
    speeds = fields.get("speeds_dps")
    if speeds is not None:
        out["speeds_dps"] = [float(x) for x in (speeds if isinstance(speeds, Iterable)
                                                and not isinstance(speeds, str) else [speeds])]
    st = fields.get("set")
    out["set"] = int(st) if st is not None and str(st).strip().lstrip("-").isdigit() else None
    return out


def identity_from_comments(comments: Iterable[str]) -> dict[str, Any]:
    """The identity fields a plain table names in its comment lines.

    ``# test_date: 2025-08-21``, ``# test_time: 16:30:31``, ``# side: left``,
    ``# joint: knee``, ``# protocol: ...``, ``# set: 2``, ``# session: KEY``
    (``=`` works as well as ``:``). Returns only the fields found (raw text).
    """
    found: dict[str, Any] = {}
    for line in comments:
        m = _COMMENT.match(str(line))
        if m and m[2]:
            key = m[1].lower()
            found["key" if key == "session" else key] = m[2]
    return found


def session_identity(metadata: Mapping[str, Any], key: str | None = None, *,
                     recorded: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The identity of a read session: its reader's, filled from the other metadata keys
    readers use (``side``, ``joint``, ``speeds_dps``), and ``key`` where one is given.

    Parameters
    ----------
    metadata : mapping
        ``Session.metadata``.
    key : str, optional
        A session key (``apply --session``): it replaces the file's own.
    recorded : mapping, optional
        The identity an isocorrect output records in its provenance (``session``): that
        of a table isocorrect wrote, read back, where its reader gives none.

    Returns
    -------
    dict
        Every key of :data:`IDENTITY_KEYS`.
    """
    own = dict(metadata.get(SESSION) or recorded or {})
    for k in ("side", "joint", "speeds_dps"):
        if own.get(k) is None and metadata.get(k) is not None:
            own[k] = metadata[k]
    if key is not None:
        own["key"] = key
    return identity(**{k: v for k, v in own.items() if k in IDENTITY_KEYS})


__all__ = ["SESSION", "IDENTITY_KEYS", "parse_date", "parse_time", "identity",
           "identity_from_comments", "session_identity"]
