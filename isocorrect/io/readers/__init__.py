"""Readers for dynamometer exports: one entry point, one :class:`Session` out.

``read_session(path)`` detects the dialect (:func:`detect_dialect`) and
returns samples in SI and in the model frame (docs/physics.md §1): time s, arm angle
α rad, α̇ rad/s, torque N·m signed (positive counter-clockwise).

Dialects: isocorrect's own tables (:mod:`.own`, tried first), plain CSV/TSV and Parquet
(:mod:`.plain`), Cybex/HUMAC CSV (:mod:`.cybex`), CON-TREX MJ .CTM (:mod:`.contrex`), C3D
analog channels (:mod:`.c3d`, needs ezc3d), and, not verified against
a real export, Biodex (:mod:`.biodex`) and IsoMed 2000 (:mod:`.isomed`).
"""

from __future__ import annotations

from pathlib import Path

from isocorrect.errors import InputError
from isocorrect.io.readers._common import decode, load
from isocorrect.io.readers.biodex import read_biodex
from isocorrect.io.readers.c3d import as_c3d_map, read_c3d
from isocorrect.io.readers.contrex import read_ctm
from isocorrect.io.readers.cybex import read_cybex
from isocorrect.io.readers.detect import DIALECTS, detect_dialect
from isocorrect.io.readers.isomed import read_isomed
from isocorrect.io.readers.own import read_own_layout
from isocorrect.io.readers.plain import read_parquet, read_plain_text
from isocorrect.io.session import check_values

__all__ = ["read_session", "detect_dialect", "DIALECTS"]


def read_session(path, *, columns: dict[str, str] | None = None,
                 angle_frame: str | None = None, units: dict[str, str] | None = None,
                 include_personal: bool = False, fs_hz: float | None = None,
                 dialect: str | None = None, default_angle_frame: str | None = None,
                 c3d_map=None, own_layout: bool = False):
    """Read one session file into a :class:`~isocorrect.io.session.Session`.

    Parameters
    ----------
    path : str, Path or bytes
        The file; ``"-"`` reads stdin. The file is never modified.
    columns : dict, optional
        Role → column name (or 1-based number) overriding detection. Roles:
        ``time, angle, velocity, torque, reference_torque, limb_angle``.
    angle_frame : str, optional
        A preset (``model``, ``knee``, ``contrex-knee``, ``elbow``, ``ankle``)
        or ``"sign,zero"``; default per dialect (``model`` for plain tables,
        ``knee`` for Cybex, ``contrex-knee`` for CON-TREX knee patterns).
    units : dict, optional
        Role → unit overriding what the header says (``{"torque": "ft-lb"}``).
    include_personal : bool
        Keep the subject's name, birth date, weight... in ``Session.metadata
        ["personal"]`` (default False: they are dropped when reading).
    fs_hz : float, optional
        Sampling rate, for a table without a time column.
    dialect : str, optional
        Force a dialect instead of detecting it.
    default_angle_frame : str, optional
        The frame of a plain table (CSV/TSV/Parquet) that has none of its own and
        no ``angle_frame``, e.g. a calibration's (default: the model frame).
        Vendor exports and tables isocorrect wrote keep their own frames.
    c3d_map : C3DMap, dict or path, optional
        A C3D file's channel map (:mod:`.c3d`, docs/c3d.md); default: the map
        beside the file (``NAME.c3d.toml`` or ``c3d-map.toml``).
    own_layout : bool
        Read a ``.csv`` in isocorrect's own column layout with
        :func:`~isocorrect.io.readers.own.read_own_layout` (pyarrow; only the own
        columns kept, the frame named as isocorrect's own) when no other option is
        given. Any table it cannot take as it is goes to the plain reader, which
        names the file, line and column of the problem.

    Returns
    -------
    Session

    Raises
    ------
    InputError
        The file cannot be read or holds no usable data (the message names the
        file and, where known, the line and column).
    ParameterError
        A bad override (unknown role, unit or frame).
    """
    return check_values(_read_any(
        path, columns=columns, angle_frame=angle_frame, units=units,
        include_personal=include_personal, fs_hz=fs_hz, dialect=dialect,
        default_angle_frame=default_angle_frame, c3d_map=c3d_map, own_layout=own_layout))


def _read_any(path, *, columns: dict[str, str] | None = None,
              angle_frame: str | None = None, units: dict[str, str] | None = None,
              include_personal: bool = False, fs_hz: float | None = None,
              dialect: str | None = None, default_angle_frame: str | None = None,
              c3d_map=None, own_layout: bool = False):
    """:func:`read_session` before its samples are checked."""
    if own_layout and _own_layout_candidate(path, columns, angle_frame, units, fs_hz, dialect,
                                            default_angle_frame):
        s = read_own_layout(path)
        if s is not None:
            return s
    raw = load(path)
    if not raw.data.strip():
        raise InputError("the file is empty", path=raw.name)
    kind = dialect or detect_dialect(raw.data)
    opts = dict(columns=columns, units=units, angle_frame=angle_frame,
                include_personal=include_personal)
    if kind == "parquet":
        return read_parquet(raw, fs_hz=fs_hz, default_frame=default_angle_frame, **opts)
    if kind == "c3d":
        return read_c3d(raw, c3d_map=as_c3d_map(c3d_map), **opts)
    return _read_text(raw, kind, opts, fs_hz, default_angle_frame)


def _read_text(raw, kind: str, opts: dict, fs_hz, default_angle_frame):
    """A text export of dialect ``kind``, decoded and handed to its reader."""
    text, enc = decode(raw)
    if kind == "contrex-ctm":
        return read_ctm(raw, text, **opts)
    if kind in ("cybex-5col", "cybex-16col"):
        return read_cybex(raw, text, dialect=kind, **opts)
    if kind == "biodex":
        return read_biodex(raw, text, **opts)
    if kind == "isomed":
        return read_isomed(raw, text, fs_hz=fs_hz, **opts)
    return read_plain_text(raw, text, fs_hz=fs_hz, encoding=enc,
                           default_frame=default_angle_frame, **opts)


def _own_layout_candidate(path, columns, angle_frame, units, fs_hz, dialect,
                          default_angle_frame) -> bool:
    """True when ``path`` may be read by :func:`read_own_layout`: a file on disk, read
    with no option that the own layout would ignore."""
    return (isinstance(path, (str, Path)) and str(path) != "-"
            and not (columns or angle_frame or units or fs_hz or dialect)
            and default_angle_frame in (None, "", "model") and Path(path).is_file())
