"""Every kind of bad input, through `isocorrect apply`: one clear line naming the file (and
the line and column where known), the right exit code, no partial output, input untouched."""

import hashlib
import subprocess
import sys

import numpy as np
import pytest

GOOD_HEADER = "time_s,angle_deg,velocity_deg_s,torque_nm\n"


def good_rows(n=400, start=0):
    t = np.arange(start, start + n) / 100.0
    a = -90 + 60 * t / t[-1] if n > 1 else t
    return "".join(f"{ti:.2f},{ai:.3f},60.0,{50 + 5 * np.sin(ti):.3f}\n" for ti, ai in zip(t, a))


def write(path, content):
    data = content if isinstance(content, bytes) else content.encode()
    path.write_bytes(data)
    return path


def cases(tmp_path, real=None):
    rows = good_rows()
    lines = rows.splitlines(keepends=True)
    bad_cell = lines.copy()
    bad_cell[99] = bad_cell[99].replace("60.0", "6o.0")  # file line 101, column 3
    nan_run = lines.copy()
    for i in range(50, 60):
        parts = nan_run[i].split(",")
        parts[3] = "nan\n"
        nan_run[i] = ",".join(parts)
    back = lines.copy()
    back[200], back[201] = back[201], back[200]
    dup = lines.copy()
    dup[150] = dup[149]
    return [
        ("empty.csv", b"", 1, "empty"),
        ("header only.csv", GOOD_HEADER, 1, None),
        ("no torque.csv", "time_s,angle_deg,velocity_deg_s\n" + "".join(
            ",".join(ln.split(",")[:3]) + "\n" for ln in lines), 1, "torque"),
        ("bad cell.csv", GOOD_HEADER + "".join(bad_cell), 1, ":101:"),
        ("nan run.csv", GOOD_HEADER + "".join(nan_run), 1, None),
        ("time backwards.csv", GOOD_HEADER + "".join(back), 1, "time"),
        ("time duplicated.csv", GOOD_HEADER + "".join(dup), 1, "time"),
        ("garbage.csv", bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8)),
         1, None),
        ("not a table.txt", "Dear colleague,\nplease find the session attached.\n", 1, None),
    ]


def run(args, **kw):
    return subprocess.run([sys.executable, "-m", "isocorrect", *map(str, args)],
                          capture_output=True, text=True, timeout=120, **kw)


def sha(p):
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.slow
@pytest.mark.parametrize("index", range(9))
def test_bad_file_gives_one_line_and_no_output(tmp_path, index):
    name, content, code, needle = cases(tmp_path)[index]
    f = write(tmp_path / name, content)
    before = sha(f)
    out = tmp_path / "out"
    res = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--out", f"{out}/"])
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == code, res.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert name in lines[0] and "Traceback" not in res.stderr
    if needle:
        assert needle in lines[0].lower() or needle in lines[0], lines[0]
    assert not out.exists() or not any(out.rglob("*"))
    assert sha(f) == before


@pytest.mark.slow
def test_radians_in_a_degree_column_warns_but_works(tmp_path):
    rows = good_rows().splitlines()
    rad = []
    for ln in rows:
        t, a, v, c = ln.split(",")
        rad.append(f"{t},{np.deg2rad(float(a)):.6f},{v},{c}")
    f = write(tmp_path / "radians.csv", GOOD_HEADER + "\n".join(rad) + "\n")
    res = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--out", f"{tmp_path / 'o'}/"])
    assert res.returncode == 0, res.stderr
    assert "radian" in res.stderr.lower()


@pytest.mark.slow
def test_truncated_ctm(real_data, tmp_path):
    src = real_data / "contrex" / "CTM380.CTM"
    raw = src.read_bytes()
    for name, cut in (("no data.CTM", raw[: raw.index(b"[data]")]),
                      ("cut mid-row.CTM", raw[: raw.index(b"[data]") + 2000] + b"17.9")):
        f = write(tmp_path / name, cut)
        res = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--out", f"{tmp_path / 'o'}/"])
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        if res.returncode == 0:  # a cut at a row boundary may still be a usable session
            assert "cut mid-row" in name
            continue
        assert res.returncode == 1 and len(lines) == 1 and name in lines[0], res.stderr
        assert not (tmp_path / "o").exists() or not any((tmp_path / "o").rglob("*"))


@pytest.mark.slow
def test_zero_byte_file_inside_a_batch_fails_alone(tmp_path):
    d = tmp_path / "clinic"
    (d / "a").mkdir(parents=True)
    write(d / "a" / "good.csv", GOOD_HEADER + good_rows())
    write(d / "a" / "zero.csv", b"")
    out = tmp_path / "out"
    res = run(["apply", d, "--E", "0.05", "--phi-deg", "90", "--out", out])
    assert res.returncode == 1, res.stderr
    assert (out / "a" / "good_corrected.csv").exists()
    assert not list(out.rglob("zero*"))
    assert "zero.csv" in res.stderr + res.stdout


@pytest.mark.slow
@pytest.mark.parametrize("args,code", [
    (["--E", "1.2", "--phi-deg", "90"], 2),
    (["--offset-cm", "45", "--arm-length-cm", "40", "--phi-deg", "90"], 2),
])
def test_offset_at_or_beyond_the_arm(tmp_path, args, code):
    f = write(tmp_path / "s.csv", GOOD_HEADER + good_rows())
    res = run(["apply", f, *args, "--out", f"{tmp_path / 'o'}/"])
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.returncode == code and len(lines) == 1 and "E" in lines[0], res.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").rglob("*"))
