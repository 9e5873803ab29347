"""numpy ↔ pyarrow without pyarrow's pandas shim.

``pyarrow.array(ndarray)`` and ``Array.to_numpy()`` import pandas on first use
(about 0.2 s) to check for pandas types. isocorrect's own tables hold only
float, integer and short text columns, which convert through their buffers
directly; anything else takes pyarrow's ordinary path.
"""

from __future__ import annotations

import numpy as np

_PRIMITIVE = {"d": "float64", "f": "float32", "l": "int64", "q": "int64", "i": "int32",
              "h": "int16", "b": "int8", "B": "uint8", "?": None}


def to_numpy(col) -> np.ndarray:
    """A pyarrow Array or ChunkedArray as a numpy array.

    Float and integer columns without nulls are read straight from their buffers;
    dictionary-encoded text becomes a fixed-width ``str`` array.
    """
    import pyarrow as pa

    chunks = col.chunks if isinstance(col, pa.ChunkedArray) else [col]
    typ = col.type
    if pa.types.is_dictionary(typ):
        labels = [np.asarray(c.dictionary.to_pylist(), dtype=str) for c in chunks]
        parts = [lab[to_numpy(c.indices)] for lab, c in zip(labels, chunks)]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=str)
    if (pa.types.is_floating(typ) or pa.types.is_integer(typ)) and col.null_count == 0:
        dt = np.dtype(typ.to_pandas_dtype())
        parts = [np.frombuffer(c.buffers()[1], dtype=dt, count=len(c),
                               offset=c.offset * dt.itemsize) for c in chunks]
        return np.concatenate(parts) if len(parts) != 1 else parts[0].copy()
    return col.to_numpy()


def from_numpy(values):
    """A pyarrow Array from a 1-D numpy array (float, int, bool or text)."""
    import pyarrow as pa

    v = np.ascontiguousarray(values)
    n = v.size
    if v.dtype.kind == "f":
        v = v.astype(np.float64, copy=False)
        return pa.Array.from_buffers(pa.float64(), n, [None, pa.py_buffer(v)])
    if v.dtype.kind in "iu" and v.dtype.itemsize == 8:
        v = v.astype(np.int64, copy=False)
        return pa.Array.from_buffers(pa.int64(), n, [None, pa.py_buffer(v)])
    if v.dtype.kind in "iub":
        v = v.astype(np.int64)
        return pa.Array.from_buffers(pa.int64(), n, [None, pa.py_buffer(v)])
    # text: a dictionary of the distinct labels, then the plain string array
    text = v.astype(str).ravel()
    labels = np.unique(text[:: max(1, n // 4096)]) if n else np.zeros(0, dtype=str)
    codes = np.searchsorted(labels, text) if labels.size else np.zeros(n, int)
    codes = np.minimum(codes, max(labels.size - 1, 0))
    if n and not np.array_equal(labels[codes], text):  # labels the sample missed
        labels, codes = np.unique(text, return_inverse=True)
    if labels.size > 256:
        return pa.array(text.tolist(), type=pa.string())
    data = [lab.encode() for lab in labels.tolist()]
    lengths = np.array([len(d) for d in data], dtype=np.int64)[codes.ravel()]
    offsets = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    table = np.frombuffer(b"".join(data), dtype=np.uint8)
    starts = np.concatenate(([0], np.cumsum([len(d) for d in data])))[codes.ravel()]
    # gather each sample's label bytes: positions start + 0..len-1
    idx = np.repeat(starts - offsets[:-1], lengths) + np.arange(int(offsets[-1]))
    body = table[idx] if idx.size else np.zeros(0, np.uint8)
    return pa.Array.from_buffers(pa.string(), n, [None, pa.py_buffer(offsets),
                                                  pa.py_buffer(body)])
