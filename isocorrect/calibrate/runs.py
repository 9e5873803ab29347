"""Reading calibration runs: the readers' ``read_session`` when present,
isocorrect's own simulated tables otherwise."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence


def read_run(path: str | Path, *, angle_frame: str | None = None, columns=None, units=None):
    """One run as a :class:`~isocorrect.io.session.Session` (model frame, SI).

    Uses :func:`isocorrect.io.readers.read_session` when it is available;
    otherwise reads a CSV written by ``isocorrect simulate``.

    Raises
    ------
    InputError
        Missing or unreadable file (one line naming it).
    """
    from isocorrect.errors import InputError

    path = Path(path)
    if not path.exists():
        raise InputError("file not found", path=path)
    try:
        from isocorrect.io.readers import read_session  # type: ignore[attr-defined]
    except ImportError:
        read_session = None
    if read_session is not None:
        return read_session(path, columns=columns, angle_frame=angle_frame, units=units)
    import pandas as pd

    from isocorrect.io.session import session_from_frame
    from isocorrect.io.write import file_sha256

    try:
        df = pd.read_csv(path, comment="#")
    except Exception as exc:  # pandas raises many kinds
        raise InputError(f"cannot read as CSV: {exc}".splitlines()[0], path=path) from None
    missing = [c for c in ("time_s", "angle_deg", "velocity_deg_s", "torque_nm")
               if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)}", path=path)
    s = session_from_frame(df, source=path)
    s.sha256 = file_sha256(path)
    return s


def read_runs(paths: Sequence[str | Path], **kwargs) -> list:
    """:func:`read_run` for each path."""
    return [read_run(p, **kwargs) for p in paths]
