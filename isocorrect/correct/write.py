"""Writing a correction: the per-sample and per-movement tables, each with its provenance.

CSV (pyarrow, the provenance as the first line) or Parquet (the provenance in the
schema metadata), written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from isocorrect.correct.result import CorrectionResult
from isocorrect.errors import UsageError


def output_names(samples_out: Path) -> tuple[Path, Path]:
    """The per-movement table's path beside the per-sample one (``<stem>_reps.csv``)."""
    samples_out = Path(samples_out)
    return samples_out, samples_out.with_name(samples_out.stem + "_reps.csv")


def _arrow_table(cols: dict[str, np.ndarray]):
    import pyarrow as pa

    from isocorrect.io.arrow import from_numpy

    arrays, names = [], []
    for k, v in cols.items():
        v = np.asarray(v)
        arrays.append(from_numpy(np.round(v, 6) if v.dtype.kind == "f" else v))
        names.append(k)
    return pa.Table.from_arrays(arrays, names=names)


def _write_csv_parallel(table, fh, min_rows: int = 200_000) -> None:
    """CSV of ``table`` into ``fh``: large tables are formatted in parts on several
    threads (pyarrow releases the GIL), then written in order; same bytes as one pass."""
    import io
    import os
    from concurrent.futures import ThreadPoolExecutor

    import pyarrow.csv as pcsv

    n = table.num_rows
    parts = min(os.cpu_count() or 1, 4, max(1, n // min_rows))
    if parts <= 1:
        pcsv.write_csv(table, fh, pcsv.WriteOptions(quoting_style="needed"))
        return
    bounds = np.linspace(0, n, parts + 1).astype(int)

    def fmt(i: int) -> bytes:
        buf = io.BytesIO()
        opts = pcsv.WriteOptions(quoting_style="needed", include_header=(i == 0))
        pcsv.write_csv(table.slice(bounds[i], bounds[i + 1] - bounds[i]), buf, opts)
        return buf.getvalue()

    with ThreadPoolExecutor(max_workers=parts - 1) as ex:
        later = [ex.submit(fmt, i) for i in range(1, parts)]
        opts = pcsv.WriteOptions(quoting_style="needed")
        pcsv.write_csv(table.slice(0, bounds[1]), fh, opts)
        for f in later:
            fh.write(f.result())


def write_columns(cols: dict[str, np.ndarray], path: Path, prov: dict[str, Any],
                  fmt: str | None = None) -> Path:
    """Write a column dict as CSV (pyarrow, provenance first line) or Parquet, atomically."""
    import json

    from isocorrect.io.write import PROVENANCE_PREFIX, atomic_write

    fmt = (fmt or ("parquet" if Path(path).suffix.lower() in (".parquet", ".pq") else "csv")).lower()
    table = _arrow_table(cols)
    if fmt == "csv":
        import pyarrow.csv as pcsv

        def writer(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                fh.write((PROVENANCE_PREFIX + json.dumps(prov, sort_keys=True,
                                                         default=str) + "\n").encode())
                _write_csv_parallel(table, fh)
    elif fmt == "parquet":
        import pyarrow.parquet as pq

        def writer(tmp: Path) -> None:
            meta = {b"isocorrect": json.dumps(prov, sort_keys=True, default=str).encode()}
            pq.write_table(table.replace_schema_metadata(meta), tmp)
    else:
        raise UsageError(f"unknown output format {fmt!r}: use csv or parquet")
    return atomic_write(path, writer)


def write_result(result: CorrectionResult, samples_out, fmt: str | None = None) -> list[Path]:
    """Write the per-sample table to ``samples_out`` and the per-movement table beside it.

    Returns
    -------
    list of Path
        The files written.
    """
    s_path, r_path = output_names(Path(samples_out))
    prov = dict(result.provenance)
    rep_cols = result.rep_columns
    prov_r = prov | {"table": "per-movement outcomes", "ratios": result.summary["ratios"]}
    write_columns(result.columns, s_path, prov | {"table": "per-sample"}, fmt)
    write_columns(rep_cols, r_path, prov_r, "csv")
    return [s_path, r_path]



__all__ = ["output_names", "write_columns", "write_result"]
