"""Tables in isocorrect's own column layout (what ``simulate`` and ``apply`` write), by pyarrow.

:func:`read_own_layout` is the reader :func:`isocorrect.io.readers.read_session` tries
first with ``own_layout=True`` on a ``.csv`` whose header holds ``time_s, angle_deg,
velocity_deg_s, torque_nm``.
It takes a table only when it is clean: every role cell a finite number, time strictly
increasing, no NUL byte. Anything else is left to the plain reader, which applies the
same checks cell by cell and names the file, line and column of the first problem.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from isocorrect.io.arrow import to_numpy
from isocorrect.io.heap import release_free_memory
from isocorrect.io.inputs import FIRST_BLOCK, binary_head
from isocorrect.io.session import Session, angle_range_warning, session_from_frame
from isocorrect.io.write import PROVENANCE_PREFIX, file_sha256, parse_provenance, sidecar_path

#: The columns that make a table isocorrect's own (model frame, degrees, N·m).
OWN_COLUMNS = ("time_s", "angle_deg", "velocity_deg_s", "torque_nm")

#: Every column the reader keeps (the rest of an own table is left out).
_WANTED = (*OWN_COLUMNS, "reference_torque_nm", "limb_angle_deg", "set", "rep", "phase",
           "speed_dps", "torque_level_nm")

#: Columns whose cells must be finite numbers (when present).
_ROLE_COLUMNS = (*OWN_COLUMNS, "reference_torque_nm", "limb_angle_deg")

#: Longest header or ``#`` line looked at, bytes (a longer one is not an own table's).
_LONGEST_LINE = 1 << 20

#: The frame of every own table: the model frame.
OWN_FRAME = {"name": "model", "sign": 1.0, "zero_deg": 0.0,
             "description": "model frame already (isocorrect's own columns)"}


def own_layout_header(path: Path) -> tuple[int, dict] | None:
    """Where an own-layout table's header is, and its provenance.

    Parameters
    ----------
    path : Path
        A file (``.csv``; any other suffix is not an own table).

    Returns
    -------
    (int, dict) or None
        The number of ``#`` lines before the header and the provenance record
        found among them or in the table's sidecar; None when the file is not comma-separated with
        isocorrect's own column names (each once), or cannot be opened.
    """
    if path.suffix.lower() != ".csv":
        return None
    try:
        with open(path, "rb") as fh:
            if binary_head(fh.read(FIRST_BLOCK)):  # judged from its first block, not read whole
                return None
            fh.seek(0)
            skip, prov = 0, {}
            for raw in iter(lambda: fh.readline(_LONGEST_LINE), b""):
                if len(raw) >= _LONGEST_LINE and not raw.endswith(b"\n"):
                    return None
                if raw.startswith(b"#"):
                    line = raw.decode("utf-8", "replace")
                    if line.startswith(PROVENANCE_PREFIX):
                        prov = parse_provenance(line[len(PROVENANCE_PREFIX):]) or prov
                    skip += 1
                    continue
                header = [h.strip().strip('"') for h in raw.decode("utf-8", "replace").split(",")]
                break
            else:
                return None
    except OSError:
        return None
    if not all(c in header for c in OWN_COLUMNS) or len(set(header)) != len(header):
        return None
    if not prov:  # the provenance sits in a sidecar beside every table isocorrect writes
        try:
            prov = parse_provenance(sidecar_path(path).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            prov = {}
    return skip, prov


class _Columns(dict):
    """The little of a DataFrame that :func:`session_from_frame` uses, over numpy arrays."""

    attrs: dict = {}

    @property
    def columns(self):
        return list(self)

    def __getitem__(self, key):
        return _Column(dict.__getitem__(self, key))


class _Column:
    def __init__(self, values):
        self.values = values

    def to_numpy(self, dtype=None):
        return self.values if dtype is None else self.values.astype(dtype, copy=False)


def _parse(path: Path, skip: int):
    """The wanted columns as a pyarrow table, or None when pyarrow cannot read them."""
    import pyarrow.csv as pcsv

    try:
        return pcsv.read_csv(path, read_options=pcsv.ReadOptions(skip_rows=skip,
                                                                 block_size=1 << 22),
                             convert_options=pcsv.ConvertOptions(
                                 include_columns=list(_WANTED), include_missing_columns=False,
                                 auto_dict_encode=True))
    except Exception:  # pyarrow raises several types for a damaged table
        return None


def _clean_columns(present: dict, n_rows: int) -> _Columns | None:
    """The columns (name → pyarrow column) as numpy when every check holds, else None.

    Role columns: numbers, no empty cell, all finite; time strictly increasing;
    at least two rows; no NUL byte in a text column. Each column is taken out of
    ``present`` as it is converted, so that its pyarrow buffers go at once.
    """
    import pyarrow as pa

    if n_rows < 2:
        return None
    cols = {}
    for c in list(present):
        col = present.pop(c)
        typ = col.type
        if c in _ROLE_COLUMNS:
            if not (pa.types.is_floating(typ) or pa.types.is_integer(typ)) or col.null_count:
                return None
        elif pa.types.is_dictionary(typ):
            if any("\x00" in str(d) for ch in col.chunks for d in ch.dictionary.to_pylist()):
                return None
        cols[c] = to_numpy(col)
        if c in _ROLE_COLUMNS and not np.isfinite(cols[c]).all():
            return None
    if not np.all(np.diff(cols["time_s"]) > 0):
        return None
    return _Columns(cols)


def read_own_layout(path) -> Session | None:
    """Read a table in isocorrect's own layout (model frame; SI after degrees → rad).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Session or None
        None when the file is not an own-layout table, or is one with anything
        the plain reader must look at cell by cell (a text or empty cell or NaN/inf
        in a role column, time not strictly increasing, a NUL byte, fewer than two
        rows): that reader then gives the error with its file, line and column.
    """
    path = Path(path)
    head = own_layout_header(path)
    if head is None:
        return None
    skip, prov = head
    hasher = ThreadPoolExecutor(max_workers=1)  # the input's SHA-256 while pyarrow parses it
    sha = hasher.submit(file_sha256, path)
    hasher.shutdown(wait=False)
    table = _parse(path, skip)
    cols = None
    if table is not None:
        n = table.num_rows
        present = {c: table.column(c) for c in _WANTED if c in table.column_names}
        del table  # the columns alone hold their buffers now
        release_free_memory(n)  # the parse's buffers, freed in sizes no array fits
        cols = _clean_columns(present, n)
    if cols is None:
        sha.cancel()
        return None
    dialect = "plain"
    if prov.get("tool") == "isocorrect":
        dialect = "simulated" if prov.get("command") == "simulate" else "isocorrect"
    s = session_from_frame(cols, source=path, dialect=dialect)
    w = angle_range_warning(s.alpha_rad)
    if w:
        s.warnings.append(w)
    s.gravity_corrected = True if dialect == "simulated" else None
    s.provenance = prov
    s.sha256 = sha.result()
    s.frame = dict(OWN_FRAME)
    return s


__all__ = ["read_own_layout", "own_layout_header", "OWN_COLUMNS"]
