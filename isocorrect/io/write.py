"""Writing outputs: atomically, and with a record of how they were made.

Every table isocorrect writes carries a provenance record (tool version, input
hashes, model and parameters, date). In CSV it is a block of ``#`` comment
lines at the top (``# isocorrect-provenance: {json}``); in Parquet it is the
schema metadata key ``isocorrect``; JSON/TOML outputs hold it under
``provenance``. Files are written to a temporary file in the target folder and
renamed over the target, so a crash never leaves a partial output.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from isocorrect.errors import InputError, UsageError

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
        :meth:`isocorrect.model.Model.describe` of the model used.
    **extra
        Anything else worth keeping (settings, seeds, warnings).
    """
    from isocorrect import __version__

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


def check_output_path(out: str | Path, inputs: list[str | Path] = ()) -> Path:
    """Refuse an output that is one of the inputs, or in a folder that cannot be written.

    Raises
    ------
    UsageError
        Output equal to an input (exit code 2).
    InputError
        Folder missing or not writable.
    """
    out = Path(out)
    for i in inputs:
        try:
            if Path(i).resolve() == out.resolve():
                raise UsageError(f"output path is the input file; choose another name",
                                 path=out)
        except OSError:
            pass
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.exists():
        raise InputError("output folder does not exist", path=folder)
    if not os.access(folder, os.W_OK):
        raise InputError("output folder is not writable", path=folder)
    return out


def atomic_write(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` then rename ``tmp_path`` over ``path``.

    The temporary file sits in the target folder (same file system), so the
    rename is atomic; on any error it is removed and the target is untouched.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write here: {exc.strerror}", path=folder) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; outputs follow the umask
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_table(df, path: str | Path, prov: dict[str, Any], fmt: str | None = None,
                float_format: str = "%.6g") -> Path:
    """Write a pandas DataFrame as CSV or Parquet, atomically, with provenance.

    Parameters
    ----------
    df : pandas.DataFrame
    path : path
        Target; ``-`` writes CSV to stdout.
    prov : dict
        The provenance record (see :func:`provenance`).
    fmt : {"csv", "parquet"}, optional
        Default from the extension (``.parquet``/``.pq`` → parquet, else CSV).
    """
    import sys

    fmt = output_format(path, fmt)
    if str(path) == "-":
        sys.stdout.write(PROVENANCE_PREFIX + json.dumps(prov, sort_keys=True) + "\n")
        df.to_csv(sys.stdout, index=False, float_format=float_format, lineterminator="\n")
        return Path("-")
    if fmt == "csv":
        def writer(tmp: Path) -> None:
            with open(tmp, "w", encoding="utf-8", newline="") as fh:
                fh.write(PROVENANCE_PREFIX + json.dumps(prov, sort_keys=True) + "\n")
                df.to_csv(fh, index=False, float_format=float_format, lineterminator="\n")
    elif fmt == "parquet":
        def writer(tmp: Path) -> None:
            import pyarrow as pa
            import pyarrow.parquet as pq

            table = pa.Table.from_pandas(df, preserve_index=False)
            meta = dict(table.schema.metadata or {})
            meta[b"isocorrect"] = json.dumps(prov, sort_keys=True).encode()
            pq.write_table(table.replace_schema_metadata(meta), tmp)
    else:
        raise UsageError(f"unknown output format {fmt!r}: use csv or parquet")
    return atomic_write(path, writer)


def write_json(obj: Any, path: str | Path) -> Path:
    """Write JSON atomically (``-``: stdout)."""
    import sys

    text = json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n"
    if str(path) == "-":
        sys.stdout.write(text)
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


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def read_provenance(path: str | Path) -> dict[str, Any]:
    """The provenance record of a file isocorrect wrote ({} if none)."""
    path = Path(path)
    if path.suffix.lower() in (".parquet", ".pq"):
        import pyarrow.parquet as pq

        meta = pq.read_schema(path).metadata or {}
        raw = meta.get(b"isocorrect")
        return json.loads(raw) if raw else {}
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if line.startswith(PROVENANCE_PREFIX):
                return json.loads(line[len(PROVENANCE_PREFIX):])
            if not line.startswith("#"):
                break
    return {}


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
                         "use .csv or .parquet, or give --format", path=path)
    return SUFFIX_FORMATS[suffix]
