"""Reading calibration runs: each file through the readers' ``read_session``."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from isocorrect.errors import InputError
from isocorrect.io.readers import read_session


def read_run(path: str | Path, *, angle_frame: str | None = None, columns=None, units=None):
    """One run as a :class:`~isocorrect.io.session.Session` (model frame, SI).

    Reads any format :func:`isocorrect.io.readers.read_session` reads, the CSV written by
    ``isocorrect simulate`` among them.

    Raises
    ------
    InputError
        Missing or unreadable file (one line naming it).
    """
    path = Path(path)
    if not path.exists():
        raise InputError("file not found", path=path)
    return read_session(path, columns=columns, angle_frame=angle_frame, units=units)


def read_runs(paths: Sequence[str | Path], **kwargs) -> list:
    """:func:`read_run` for each path."""
    return [read_run(p, **kwargs) for p in paths]
