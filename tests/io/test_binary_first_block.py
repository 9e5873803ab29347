"""A binary file is refused from its first block on every reader path, the own-layout fast
path included: a large all-NUL (or control-byte) ``.csv`` is refused naming the file with
at most a few blocks read into memory, never the whole file."""

from __future__ import annotations

import tracemalloc

import pytest

from isocorrect.errors import InputError
from isocorrect.io.readers import read_session

SIZE = 48 << 20  # 48 MiB


def _write(path, pattern: bytes) -> None:
    chunk = (pattern * (1 << 20))[: 1 << 20]
    with open(path, "wb") as fh:
        for _ in range(SIZE >> 20):
            fh.write(chunk)


@pytest.mark.parametrize("pattern", [b"\x00", b"\x01\x02\x03\n", b"time_s,angle_deg\n\x00"])
@pytest.mark.parametrize("own_layout", [True, False])
def test_a_binary_file_is_refused_without_being_read_whole(tmp_path, pattern, own_layout):
    p = tmp_path / "session.csv"
    _write(p, pattern)
    tracemalloc.start()
    try:
        with pytest.raises(InputError) as ex:
            read_session(p, own_layout=own_layout)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "binary" in str(ex.value) and str(p) in str(ex.value)
    assert peak < 4 << 20, f"{peak / 1e6:.1f} MB held to refuse a {SIZE >> 20} MiB file"
