"""Tables in isocorrect's own layout with bad time or bad cells: every command refuses them alike.

Each variant is a mutated copy of the sample session (isocorrect's own columns, read by
the pyarrow reader behind ``read_session``). Every command that reads it must exit 1 with
one line naming the file and the line of the bad row, print nothing on stdout and write
no output.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from _cli import run

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data" / "knee_60dps.csv"


def _rows() -> tuple[list[str], int, list[str]]:
    lines = SAMPLE.read_text().splitlines(keepends=True)
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    return lines, header, lines[header].strip().split(",")


def _set_cell(line: str, j: int, value: str) -> str:
    cells = line.rstrip("\n").split(",")
    cells[j] = value
    return ",".join(cells) + "\n"


def _time_backwards(lines, i, j):
    t_prev = float(lines[i - 1].split(",")[j])
    lines[i] = _set_cell(lines[i], j, repr(t_prev - 0.5))


def _time_repeats(lines, i, j):
    lines[i] = _set_cell(lines[i], j, lines[i - 1].split(",")[j])


def _time_jumps_back(lines, i, j):
    # a second recording appended: time starts again from zero
    t0 = float(lines[i].split(",")[j])
    for k in range(i, len(lines)):
        t = float(lines[k].split(",")[j])
        lines[k] = _set_cell(lines[k], j, f"{t - t0:.6g}")


def _cell(value):
    def mutate(lines, i, j):
        lines[i] = _set_cell(lines[i], j, value)
    return mutate


#: (name, column, mutation): time that goes backwards, repeats or starts again; a text,
#: empty, NaN/inf or NUL cell in each role column.
VARIANTS = [
    ("time-backwards", "time_s", _time_backwards),
    ("time-repeats", "time_s", _time_repeats),
    ("time-jumps-back", "time_s", _time_jumps_back),
    ("time-nan", "time_s", _cell("nan")),
    ("angle-text", "angle_deg", _cell("abc")),
    ("angle-inf", "angle_deg", _cell("inf")),
    ("velocity-inf", "velocity_deg_s", _cell("inf")),
    ("velocity-empty", "velocity_deg_s", _cell("")),
    ("torque-nan", "torque_nm", _cell("nan")),
    ("torque-minus-inf", "torque_nm", _cell("-inf")),
    ("torque-text", "torque_nm", _cell("12..5")),
    ("torque-nul", "torque_nm", _cell("1\x002")),
    ("reference-inf", "reference_torque_nm", _cell("inf")),
]


def _variant(tmp_path: Path, k: int) -> tuple[Path, int]:
    """The variant ``k`` written to a file, and the (1-based) line of its bad row."""
    name, column, mutate = VARIANTS[k]
    lines, header, names = _rows()
    rng = np.random.default_rng(k)
    # a data row, not the first ones; a NUL byte past the first 64 KB (nearer the top the
    # whole file is binary data: the next test)
    lo = len(lines) - 20 if "nul" in name else header + 3
    i = int(rng.integers(lo, len(lines) - 1))
    mutate(lines, i, names.index(column))
    path = tmp_path / f"{name}.csv"
    path.write_bytes("".join(lines).encode())
    return path, i + 1


def _command(cmd: str, path: Path, out: Path) -> list:
    if cmd == "apply":
        return ["apply", path, "--E", "0.05", "--phi-deg", "90", "--out", f"{out}/"]
    if cmd == "estimate-offset":
        return ["estimate-offset", path, "--arm-length-cm", "40", "-o", out / "cal.toml"]
    if cmd == "compare":
        return ["compare", path, "--model", "offset"]
    return ["inspect", path]


@pytest.mark.parametrize("cmd", ["inspect", "apply", "compare", "estimate-offset"])
@pytest.mark.parametrize("k", range(len(VARIANTS)), ids=[v[0] for v in VARIANTS])
def test_every_command_refuses_the_bad_row_with_its_line(tmp_path, capsys, k, cmd):
    path, line = _variant(tmp_path, k)
    before = path.read_bytes()
    out = tmp_path / "out"
    out.mkdir()
    code, stdout, stderr = run(_command(cmd, path, out), capsys)
    assert code == 1, stderr
    assert stdout == ""
    lines = [x for x in stderr.splitlines() if x.strip()]
    assert len(lines) == 1, stderr
    assert re.search(rf"{re.escape(path.name)}:{line}:\d+: ", lines[0]), lines[0]
    assert "Traceback" not in stderr
    assert list(out.iterdir()) == []  # no output, not even a partial one
    assert path.read_bytes() == before  # the input untouched


def test_a_nul_byte_near_the_top_is_binary_data_for_every_command(tmp_path, capsys):
    lines, header, _ = _rows()
    lines[header + 2] = lines[header + 2][:4] + "\x00" + lines[header + 2][4:]
    path = tmp_path / "nul.csv"
    path.write_bytes("".join(lines).encode())
    for cmd in ("inspect", "apply", "compare", "estimate-offset"):
        out = tmp_path / cmd
        out.mkdir()
        code, stdout, stderr = run(_command(cmd, path, out), capsys)
        assert code == 1, (cmd, stderr)
        assert stdout == "" and list(out.iterdir()) == []
        assert stderr.strip().startswith(f"error: {path}: not a text export"), stderr


def test_the_clean_sample_is_read_by_the_own_layout_reader():
    from isocorrect.io.readers import read_session
    from isocorrect.io.readers.own import OWN_FRAME, read_own_layout

    s = read_own_layout(SAMPLE)
    assert s is not None and s.frame == OWN_FRAME
    via = read_session(SAMPLE, own_layout=True)
    assert via.frame == OWN_FRAME
    plain = read_session(SAMPLE)  # the plain reader: the same samples
    assert np.array_equal(plain.torque_nm, s.torque_nm)
    assert np.array_equal(plain.time_s, s.time_s)
    assert np.array_equal(via.torque_nm, s.torque_nm)
    assert np.all(np.diff(s.time_s) > 0)
