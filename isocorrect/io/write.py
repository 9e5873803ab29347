"""Writing outputs: atomically, and with a record of how they were made.

Every table isocorrect writes carries a provenance record (tool version, input
hashes, model and parameters, date). Beside a CSV it is a sidecar
``NAME.provenance.json`` (so the CSV itself opens in any tool with no options);
a Parquet table also holds it in its schema metadata (key ``isocorrect``);
JSON/TOML outputs hold it under ``provenance``. The sidecar also records the
table's row count and SHA-256, which a batch checks before it skips a file.
Tables written to stdout start with one ``# isocorrect-provenance: {json}``
line (a stream has no sidecar). Files are written to a temporary file in the
target folder and renamed over the target (:mod:`isocorrect.io.atomic`), so a
crash never leaves a partial output; every record passes through the run's
scrubber (:mod:`isocorrect.io.privacy`). See docs/guarantees.md.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from isocorrect import __version__
from isocorrect.errors import InputError, UsageError
from isocorrect.io.arrow import from_numpy
from isocorrect.io.atomic import (atomic_write, check_output_path, in_place_device,  # noqa: F401
                                  os_reason)
from isocorrect.io.privacy import scrub_record

PROVENANCE_PREFIX = "# isocorrect-provenance: "


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def provenance(*, command: str, inputs: dict[str, str] | None = None,
               model: dict[str, Any] | None = None, **extra: Any) -> dict[str, Any]:
    """A provenance record.

    Parameters
    ----------
    command
        What made the output (``simulate``, ``apply``...).
    inputs
        Input file name → SHA-256.
    model
        :meth:`isocorrect.physics.model.Model.describe` of the model used.
    **extra
        Anything else worth keeping (settings, seeds, warnings).
    """
    rec: dict[str, Any] = {
        "tool": "isocorrect",
        "version": __version__,
        "command": command,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "inputs": inputs or {},
    }
    if model is not None:
        rec["model"] = model
    rec.update(extra)
    return rec


def write_json(obj: Any, path: str | Path) -> Path:
    """Write JSON atomically (``-``: stdout), every known personal name in public form."""
    text = json.dumps(scrub_record(obj), indent=2, sort_keys=False,
                      default=json_default) + "\n"
    if str(path) == "-":
        write_stdout(text.encode())
        return Path("-")

    def writer(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")
    return atomic_write(path, writer)


def to_plain(obj: Any, *, drop_none: bool = False, sort_keys: bool = False,
             nan_to_none: bool = False) -> Any:
    """``obj`` in plain Python for JSON/TOML: numpy scalars and arrays, tuples and paths
    converted, recursively.

    Parameters
    ----------
    obj : Any
    drop_none : bool
        Leave out dict entries whose value is None (TOML has no null).
    sort_keys : bool
        Dicts with sorted (string) keys: the same settings give the same text.
    nan_to_none : bool
        NaN and ±inf become None (strict JSON has no such numbers).
    """
    import math

    import numpy as np

    def conv(x):
        if isinstance(x, dict):
            items = sorted(x.items(), key=lambda kv: str(kv[0])) if sort_keys else x.items()
            return {str(k): conv(v) for k, v in items if not (drop_none and v is None)}
        if isinstance(x, (list, tuple)):
            return [conv(v) for v in x]
        if isinstance(x, np.ndarray):
            return conv(x.tolist())
        if isinstance(x, np.generic):
            x = x.item()
        if isinstance(x, Path):
            return str(x)
        if nan_to_none and isinstance(x, float) and not math.isfinite(x):
            return None
        return x

    return conv(obj)


def json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


#: Output extensions and the format they mean.
SUFFIX_FORMATS = {".csv": "csv", "": "csv", ".parquet": "parquet", ".pq": "parquet"}


def output_format(path: str | Path, fmt: str | None = None) -> str:
    """The table format for ``path``: ``fmt`` if given, else from the extension.

    Raises
    ------
    UsageError
        An unknown format or extension (e.g. ``.xlsx``).
    """
    if fmt is not None:
        if fmt.lower() not in ("csv", "parquet"):
            raise UsageError(f"unknown output format {fmt!r}: use csv or parquet")
        return fmt.lower()
    return _format_from_suffix(path)


def _format_from_suffix(path: str | Path) -> str:
    """csv or parquet from the file name; an unknown extension is a usage error."""
    suffix = Path(str(path)).suffix.lower()
    if str(path) == "-":
        return "csv"
    if suffix not in SUFFIX_FORMATS:
        raise UsageError(f"cannot tell the output format from the extension {suffix!r}: "
                         "use .csv or .parquet, or give `fmt`", path=path, param="fmt")
    return SUFFIX_FORMATS[suffix]


# -- stdout ---------------------------------------------------------------------------

def write_stdout(data: bytes) -> None:
    """Write ``data`` to stdout, flushed.

    Raises
    ------
    InputError
        stdout cannot take it (``/dev/full``, a full disk): one line; stdout is then
        pointed at the null device so that the exit does not fail a second time.
    BrokenPipeError
        The reader went away (``| head``): the command line ends quietly.
    """
    try:
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise stdout_failed(os_reason(exc)) from None


def stdout_failed(reason: str) -> InputError:
    """The error for a write to stdout that failed (``reason`` in words); stdout is then
    pointed at the null device so that the exit does not fail a second time."""
    _stdout_to_null()
    return InputError(f"cannot write: {reason}", path="<stdout>")


def _stdout_to_null() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


# -- provenance sidecars ------------------------------------------------------------------

#: The sidecar beside each output: ``NAME`` + this.
SIDECAR_SUFFIX = ".provenance.json"


def sidecar_path(path: str | Path) -> Path:
    """``out/x_corrected.csv`` → ``out/x_corrected.csv.provenance.json``."""
    path = Path(path)
    return path.with_name(path.name + SIDECAR_SUFFIX)


def public_record(prov: dict[str, Any]) -> dict[str, Any]:
    """``prov`` as written: every personal name the run knows in public form, unless its
    settings say the names are kept (``--show-personal``)."""
    settings = prov.get("settings") if isinstance(prov, dict) else None
    if isinstance(settings, dict) and settings.get("include_personal"):
        return prov
    return scrub_record(prov)


def _dumps(prov: dict[str, Any]) -> str:
    return json.dumps(prov, sort_keys=True, default=str)


def write_sidecar(path: str | Path, prov: dict[str, Any], *, rows: int, sha256: str,
                  fmt: str) -> Path | None:
    """Write ``path``'s provenance sidecar, with the output's row count and SHA-256.

    Nothing is written beside a device (``/dev/null``) or stdout.

    Returns
    -------
    Path or None
        The sidecar written.
    """
    if str(path) == "-" or in_place_device(path):
        return None
    rec = dict(prov)
    rec["output"] = {"file": Path(path).name, "format": fmt, "rows": int(rows),
                     "bytes": os.stat(path).st_size, "sha256": sha256}
    text = json.dumps(rec, sort_keys=True, indent=1, default=str) + "\n"
    side = sidecar_path(path)
    return atomic_write(side, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def parse_provenance(text: str | bytes) -> dict[str, Any]:
    """The provenance record in ``text`` (a comment line's JSON, a sidecar, Parquet
    metadata): ``{}`` when it is not JSON or not a JSON object (a damaged or foreign record
    is no provenance, never an error of the table it describes)."""
    try:
        rec = json.loads(text)
    except (ValueError, RecursionError):
        return {}
    return rec if isinstance(rec, dict) else {}


def read_provenance(path: str | Path) -> dict[str, Any]:
    """The provenance record of a file isocorrect wrote ({} if none).

    Read from the sidecar (:func:`sidecar_path`), else from a Parquet table's
    metadata, else from a ``# isocorrect-provenance:`` first line (stdout tables,
    and files written by earlier versions).

    Raises
    ------
    ValueError
        The record is there but is not valid JSON.
    """
    path = Path(path)
    side = sidecar_path(path)
    if side.is_file():
        rec = json.loads(side.read_text(encoding="utf-8", errors="replace"))
        return rec if isinstance(rec, dict) else {}
    if path.suffix.lower() in (".parquet", ".pq"):
        import pyarrow.parquet as pq

        meta = pq.read_schema(path).metadata or {}
        raw = meta.get(b"isocorrect")
        rec = json.loads(raw) if raw else {}
        return rec if isinstance(rec, dict) else {}
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith(PROVENANCE_PREFIX):
                rec = json.loads(line[len(PROVENANCE_PREFIX):])
                return rec if isinstance(rec, dict) else {}
            if not line.startswith("#"):
                break
    return {}


def verify_output(path: str | Path, prov: dict[str, Any] | None = None) -> str | None:
    """Why ``path`` is not the file its sidecar describes, or None when it is.

    Checks the size and the SHA-256 recorded when it was written.

    Returns
    -------
    str or None
        ``"no checksum recorded"``, ``"truncated or changed since it was written"``...
    """
    path = Path(path)
    prov = read_provenance(path) if prov is None else prov
    rec = prov.get("output") if isinstance(prov, dict) else None
    if not isinstance(rec, dict) or not rec.get("sha256"):
        return "no row count or checksum recorded"
    try:
        if os.stat(path).st_size != rec.get("bytes"):
            return "truncated or changed since it was written"
        if file_sha256(path) != rec["sha256"]:
            return "changed since it was written (checksum differs)"
    except OSError:
        return "unreadable"
    return None


# -- tables -------------------------------------------------------------------------------

#: Rows of a Parquet row group (each written from its own block of the columns).
WRITE_BLOCK_ROWS = 500_000

#: Rows of CSV formatted at a time: bounds the extra memory a write takes.
CSV_BLOCK_ROWS = 32_768


class _HashingFile:
    """A binary sink that hashes (SHA-256) and counts what it passes on."""

    def __init__(self, fh):
        self._fh = fh
        self.sha = hashlib.sha256()
        self.closed = False

    def write(self, data) -> int:
        self.sha.update(data)
        return self._fh.write(data)

    def flush(self) -> None:
        self._fh.flush()

    def writable(self) -> bool:
        return True


def _table_format(path, fmt: str | None) -> str:
    """csv or parquet: ``fmt``, else parquet for ``.parquet``/``.pq``, else csv."""
    if fmt is not None:
        if fmt.lower() not in ("csv", "parquet"):
            raise UsageError(f"unknown output format {fmt!r}: use csv or parquet")
        return fmt.lower()
    return "parquet" if Path(str(path)).suffix.lower() in (".parquet", ".pq") else "csv"


def _n_rows(cols) -> int:
    if hasattr(cols, "n_rows"):
        return cols.n_rows
    return len(next(iter(cols.values()))) if cols else 0


def _rows(cols, name: str, start: int, stop: int | None) -> np.ndarray:
    """Rows ``start:stop`` of column ``name``; a table that makes its columns on demand
    (:class:`~isocorrect.correct.result.SampleTable`) makes these rows alone."""
    if hasattr(cols, "column"):
        return cols.column(name, start, stop)
    return np.asarray(cols[name])[start:stop]


def _arrow_table(cols, start: int = 0, stop: int | None = None):
    """Rows ``start:stop`` of ``cols`` as a pyarrow table, floats rounded to 6 decimals
    (float32 columns widened to float64: no output is single precision)."""
    import pyarrow as pa

    arrays, names = [], []
    for k in cols:
        v = _rows(cols, k, start, stop)
        if v.dtype.kind == "f":
            v = np.round(v.astype(np.float64, copy=False), 6)
        arrays.append(from_numpy(v))
        names.append(k)
    return pa.Table.from_arrays(arrays, names=names)


def _csv_block(cols, lo: int, hi: int, header: bool) -> bytes:
    """Rows ``lo:hi`` of ``cols`` as CSV bytes (the header too when ``header``)."""
    import io

    import pyarrow.csv as pcsv

    buf = io.BytesIO()
    pcsv.write_csv(_arrow_table(cols, lo, hi), buf,
                   pcsv.WriteOptions(quoting_style="needed", include_header=header))
    return buf.getvalue()


def _write_csv_blocks(cols, fh) -> None:
    """CSV of ``cols`` into ``fh``, :data:`CSV_BLOCK_ROWS` rows at a time.

    Blocks are formatted on a few threads (pyarrow releases the GIL) and written in
    order, with at most one block per thread waiting: the same bytes as one pass, and
    the extra memory of a write stays a few blocks whatever the table's length.
    """
    from collections import deque
    from concurrent.futures import ThreadPoolExecutor

    n = _n_rows(cols)
    starts = range(0, max(n, 1), CSV_BLOCK_ROWS)
    threads = min(os.cpu_count() or 1, 4, len(starts))
    if threads <= 1:
        for lo in starts:
            fh.write(_csv_block(cols, lo, lo + CSV_BLOCK_ROWS, lo == 0))
        return
    with ThreadPoolExecutor(max_workers=threads) as ex:
        pending: deque = deque()
        for lo in starts:
            pending.append(ex.submit(_csv_block, cols, lo, lo + CSV_BLOCK_ROWS, lo == 0))
            if len(pending) > threads:
                fh.write(pending.popleft().result())
        while pending:
            fh.write(pending.popleft().result())


def _csv_writer(cols, state: dict):
    def writer(tmp: Path) -> None:
        with open(tmp, "wb") as raw:
            fh = _HashingFile(raw)
            _write_csv_blocks(cols, fh)
            state["sha256"] = fh.sha.hexdigest()
    return writer


class _StdoutSink:
    def write(self, data) -> int:
        write_stdout(bytes(data))
        return len(data)


def _parquet_writer(cols, prov_text: str, state: dict):
    def writer(tmp: Path) -> None:
        import pyarrow.parquet as pq

        n = _n_rows(cols)
        meta = {b"isocorrect": prov_text.encode()}
        first = _arrow_table(cols, 0, WRITE_BLOCK_ROWS)
        with pq.ParquetWriter(str(tmp), first.schema.with_metadata(meta)) as w:
            w.write_table(first.replace_schema_metadata(meta))
            for lo in range(WRITE_BLOCK_ROWS, n, WRITE_BLOCK_ROWS):
                w.write_table(_arrow_table(cols, lo, lo + WRITE_BLOCK_ROWS)
                              .replace_schema_metadata(meta))
        state["sha256"] = None if in_place_device(tmp) else file_sha256(tmp)
    return writer


def write_columns(cols, path: Path, prov: dict[str, Any], fmt: str | None = None) -> Path:
    """Write a column dict as CSV or Parquet, atomically, with its provenance sidecar.

    Parameters
    ----------
    cols : dict of ndarray, or SampleTable
        Columns of equal length (float, int or text); a
        :class:`~isocorrect.correct.result.SampleTable` is written block by block
        (its whole columns are never made).
    path : Path
        Target; ``-`` writes CSV to stdout (after one ``# isocorrect-provenance:`` line).
    prov : dict
        The provenance record (:func:`provenance`); names in public form (:func:`public_record`).
    fmt : {"csv", "parquet"}, optional
        Default from the extension (``.parquet``/``.pq``, else CSV).

    Returns
    -------
    Path

    Raises
    ------
    UsageError
        Unknown format, or a target that is not a regular file.
    InputError
        The write failed (one line naming the file; nothing left behind).
    """
    fmt = _table_format(path, fmt)
    prov = public_record(prov)
    if str(path) == "-":
        write_stdout((PROVENANCE_PREFIX + _dumps(prov) + "\n").encode())
        _write_csv_blocks(cols, _StdoutSink())
        return Path("-")
    state: dict[str, Any] = {}
    writer = _csv_writer(cols, state) if fmt == "csv" else _parquet_writer(cols, _dumps(prov),
                                                                           state)
    atomic_write(path, writer)
    if state.get("sha256"):
        write_sidecar(path, prov, rows=_n_rows(cols), sha256=state["sha256"], fmt=fmt)
    return Path(path)


def output_names(samples_out: Path) -> tuple[Path, Path]:
    """The per-movement table's path beside the per-sample one (``<stem>_reps.csv``)."""
    samples_out = Path(samples_out)
    return samples_out, samples_out.with_name(samples_out.stem + "_reps.csv")


def write_result(result, samples_out, fmt: str | None = None) -> list[Path]:
    """Write a correction's per-sample table to ``samples_out`` and the per-movement table
    beside it (:func:`output_names`), each with its provenance sidecar.

    Parameters
    ----------
    result : isocorrect.correct.result.CorrectionResult
    samples_out : path
    fmt : {"csv", "parquet"}, optional
        Of the per-sample table (the per-movement one is CSV).

    Returns
    -------
    list of Path
        The tables written.
    """
    s_path, r_path = output_names(Path(samples_out))
    prov = dict(result.provenance)
    prov_r = prov | {"table": "per-movement outcomes", "ratios": result.summary["ratios"]}
    write_columns(result.columns, s_path, prov | {"table": "per-sample"}, fmt)
    write_columns(result.rep_columns, r_path, prov_r, "csv")
    return [s_path, r_path]


def write_table(df, path: str | Path, prov: dict[str, Any], fmt: str | None = None,
                float_format: str = "%.6g") -> Path:
    """Write a pandas DataFrame as CSV or Parquet, atomically, with its provenance sidecar.

    Parameters
    ----------
    df : pandas.DataFrame
    path : path
        Target; ``-`` writes CSV to stdout (after one ``# isocorrect-provenance:`` line).
    prov : dict
        The provenance record (see :func:`provenance`).
    fmt : {"csv", "parquet"}, optional
        Default from the extension (``.parquet``/``.pq`` → parquet, else CSV).
    float_format : str
        CSV number format.
    """
    fmt = output_format(path, fmt)
    prov = public_record(prov)
    if str(path) == "-":
        text = df.to_csv(index=False, float_format=float_format, lineterminator="\n")
        write_stdout((PROVENANCE_PREFIX + _dumps(prov) + "\n" + text).encode())
        return Path("-")
    if fmt == "csv":
        def writer(tmp: Path) -> None:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                df.to_csv(fh, index=False, float_format=float_format, lineterminator="\n")
    else:
        def writer(tmp: Path) -> None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            meta = dict(table.schema.metadata or {})
            meta[b"isocorrect"] = _dumps(prov).encode()
            pq.write_table(table.replace_schema_metadata(meta), tmp)
    atomic_write(path, writer)
    if not in_place_device(path):
        write_sidecar(path, prov, rows=len(df), sha256=file_sha256(path), fmt=fmt)
    return Path(path)


__all__ = ["PROVENANCE_PREFIX", "SIDECAR_SUFFIX", "file_sha256", "provenance", "write_json",
           "to_plain", "output_format", "write_stdout", "sidecar_path", "public_record",
           "write_sidecar", "parse_provenance", "read_provenance", "verify_output", "write_columns",
           "write_result",
           "output_names", "write_table", "atomic_write", "check_output_path"]
