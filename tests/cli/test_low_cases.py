"""Damaged values and unusable places, generated per class and run through every command they
apply to: each is one error line naming the file (line where known) or the option, exit 1 for
input and 2 for usage, no traceback, nothing written.

Classes: a CON-TREX header value that is not a number (markers, anatomical zero, sampling
rate) or a file without one valid arm position; a provenance record that is not a JSON
object; a calibration nested too deeply to parse; torque or speed no dynamometer reads; two
role columns of one name; a sampling rate out of range; a file output named as a folder
(``x.csv/``); a folder output that cannot be made; an input nobody may read; stdout that
cannot take the output; a file-size limit in the middle of a set of outputs."""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
PHOTO = ROOT / "sample_data" / "photo" / "knee_rest.png"
RUN_OPTS = ["--E", "0.05", "--phi-deg", "90"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A simulated isokinetic run with a reference, an isometric calibration table, and a
    folder of corrected outputs."""
    from isocorrect.cli.main import main

    d = tmp_path_factory.mktemp("low")
    for argv in (["simulate", "-o", str(d / "run.csv"), "--effects", "offset", "--set", "E=0.08",
                  "--set", "phi_deg=100", "--noise-nm", "0.2"],
                 ["simulate", "-o", str(d / "iso.csv"), "--effects", "offset", "--set", "E=0.08",
                  "--set", "phi_deg=100", "--noise-nm", "0.2", "--protocol", "isometric",
                  "--n-angles", "3", "--hold-s", "1"],
                 ["apply", str(d / "run.csv"), *RUN_OPTS, "-o", str(d / "corr") + "/"]):
        try:
            main(["--quiet", *argv])
        except SystemExit as exc:
            assert exc.code in (0, None)
    return d


def _one_line(code, err, want_code, *needles):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == want_code, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and "Errno" not in err and "Error:" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def _commands(path: Path, out: Path) -> dict[str, list[str]]:
    return {"inspect": ["inspect", str(path)],
            "apply": ["apply", str(path), *RUN_OPTS, "-o", str(out / "o.csv")],
            "compare": ["compare", str(path)],
            "estimate-offset": ["estimate-offset", str(path), "--arm-length-cm", "40"]}


# -- CON-TREX header values ---------------------------------------------------------------

CTM_HEADER = {
    "marker abc": (b"move 1\t1459", b"move 1\tabc"),
    "marker negative": (b"move 1\t1459", b"move 1\t-3"),
    "marker fraction": (b"move 2\t1869", b"move 2\t18.5"),
    "zero nan": (b"anatomical zero\t 260", b"anatomical zero\tnan"),
    "zero inf": (b"anatomical zero\t 260", b"anatomical zero\tinf"),
    "zero text": (b"anatomical zero\t 260", b"anatomical zero\tnull"),
    "zero huge": (b"anatomical zero\t 260", b"anatomical zero\t1e9"),
    "rate tiny": (b"samplingrate\t256", b"samplingrate\t1e-300"),
    "rate nan": (b"samplingrate\t256", b"samplingrate\tnan"),
    "rate huge": (b"samplingrate\t256", b"samplingrate\t1e300"),
}


@pytest.mark.parametrize("command", ["inspect", "apply", "compare"])
@pytest.mark.parametrize("case", sorted(CTM_HEADER))
def test_a_ctm_header_value_that_is_not_a_number_is_one_line_with_its_line(
        real_data, tmp_path, capsys, command, case):
    raw = (real_data / "contrex" / "CTM380.CTM").read_bytes()
    old, new = CTM_HEADER[case]
    assert old in raw
    f = tmp_path / "damaged.CTM"
    f.write_bytes(raw.replace(old, new, 1))
    code, out, err = run(_commands(f, tmp_path)[command], capsys)
    line = _one_line(code, err, 1, "damaged.CTM:")
    assert line.split(":")[2].strip() != "", line  # file:LINE: ...
    assert not (tmp_path / "o.csv").exists() and out == ""


@pytest.mark.parametrize("command", ["inspect", "apply"])
@pytest.mark.parametrize("angle", [b"-260.3", b"99999", b"-1000", b"181"])
def test_a_ctm_without_one_valid_arm_position_is_refused(real_data, tmp_path, capsys, command,
                                                          angle):
    raw = (real_data / "contrex" / "CTM380.CTM").read_bytes()
    i = raw.index(b"[data]")
    rows = raw[i:].split(b"\r\n")
    for k, r in enumerate(rows):
        cells = r.split(b"\t")
        if len(cells) == 3 and cells[0].strip() != b"0":
            rows[k] = b"\t".join(cells[:2] + [angle])
    f = tmp_path / "no position.CTM"
    f.write_bytes(raw[:i] + b"\r\n".join(rows))
    code, _, err = run(_commands(f, tmp_path)[command], capsys)
    _one_line(code, err, 1, "no position.CTM", "arm position")
    assert not (tmp_path / "o.csv").exists()


# -- provenance records -----------------------------------------------------------------------

@pytest.mark.parametrize("command", ["inspect", "apply", "compare"])
@pytest.mark.parametrize("record", ["[1, 2]", '"text"', "3", "null", "true", "{", "[[[[[[["])
def test_a_provenance_line_that_is_not_a_json_object_is_no_provenance(files, tmp_path, capsys,
                                                                      command, record):
    f = tmp_path / "prov.csv"
    f.write_text(f"# isocorrect-provenance: {record}\n" + (files / "run.csv").read_text())
    code, _, err = run(_commands(f, tmp_path)[command], capsys)
    assert code == 0, err
    assert "Traceback" not in err and "AttributeError" not in err


@pytest.mark.parametrize("record", ["[1]", '"x"', "{"])
def test_summarize_names_a_sidecar_that_is_not_a_record(files, tmp_path, capsys, record):
    corr = tmp_path / "corr"
    shutil.copytree(files / "corr", corr)
    side = next(corr.glob("*_reps.csv.provenance.json"))
    side.write_text(record)
    code, _, err = run(["summarize", corr, "-o", tmp_path / "s.csv"], capsys)
    _one_line(code, err, 1, side.name, "provenance")
    assert not list(tmp_path.glob("s*"))


# -- calibration nested too deeply ------------------------------------------------------------

DEPTH = 100_000
DEEP = {"object.json": '{"a":' * DEPTH + "1" + "}" * DEPTH,
        "array.json": "[" * DEPTH + "]" * DEPTH,
        "array.toml": "E = " + "[" * DEPTH + "]" * DEPTH + "\n",
        "inline.toml": "E = " + "{b=" * DEPTH + "1" + "}" * DEPTH + "\n",
        "list.json": "[1, 2]"}


@pytest.mark.parametrize("command", ["apply", "report"])
@pytest.mark.parametrize("name", sorted(DEEP))
def test_a_calibration_nested_too_deeply_is_one_line(files, tmp_path, capsys, command, name):
    cal = tmp_path / f"cal-{name}"
    cal.write_text(DEEP[name])
    out = tmp_path / ("o.csv" if command == "apply" else "rep")
    code, _, err = run([command, files / "run.csv", "--calibration", cal, "-o", out], capsys)
    _one_line(code, err, 1, cal.name)
    assert not out.exists()


# -- values no dynamometer reads ----------------------------------------------------------------

def _with_column(src: Path, dst: Path, column: str, value: str) -> Path:
    lines = src.read_text().splitlines()
    head = lines[0].split(",")
    j = head.index(column)
    rows = [lines[0]]
    for ln in lines[1:]:
        cells = ln.split(",")
        cells[j] = value
        rows.append(",".join(cells))
    dst.write_text("\n".join(rows) + "\n")
    return dst


@pytest.mark.parametrize("command", ["inspect", "apply", "compare", "estimate-offset"])
@pytest.mark.parametrize("column,value", [("torque_nm", "1e308"), ("torque_nm", "-1e300"),
                                          ("torque_nm", "2e5"), ("velocity_deg_s", "1e308"),
                                          ("reference_torque_nm", "1e200")])
def test_a_reading_no_dynamometer_gives_is_refused(files, tmp_path, capsys, command, column,
                                                   value):
    src = files / ("iso.csv" if command == "estimate-offset" else "run.csv")
    f = _with_column(src, tmp_path / "huge.csv", column, value)
    code, out, err = run(_commands(f, tmp_path)[command], capsys)
    _one_line(code, err, 1, "huge.csv", "not a dynamometer reading")
    assert out == "" and not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("command", ["inspect", "apply", "compare"])
@pytest.mark.parametrize("column", ["torque_nm", "angle_deg", "time_s"])
def test_two_role_columns_of_one_name_are_refused(files, tmp_path, capsys, command, column):
    lines = (files / "run.csv").read_text().splitlines()
    j = lines[0].split(",").index(column)
    f = tmp_path / "twice.csv"
    f.write_text("\n".join(ln + "," + ln.split(",")[j] for ln in lines) + "\n")
    code, _, err = run(_commands(f, tmp_path)[command], capsys)
    _one_line(code, err, 1, "twice.csv", f"'{column}'", "--column")
    # naming the column by its number reads the file
    if command == "inspect":
        role = {"torque_nm": "torque", "angle_deg": "angle", "time_s": "time"}[column]
        code, _, err = run(["inspect", f, "--column", f"{role}={j + 1}"], capsys)
        assert code == 0, err


@pytest.mark.parametrize("command", ["inspect", "compare", "diagnose", "estimate-offset",
                                     "simulate"])
@pytest.mark.parametrize("fs", ["1e-300", "1e-5", "1e9"])
def test_a_sampling_rate_out_of_range_is_a_usage_error(files, tmp_path, capsys, command, fs):
    argv = {"inspect": ["inspect", files / "run.csv"],
            "compare": ["compare", files / "run.csv"],
            "diagnose": ["diagnose", files / "run.csv"],
            "estimate-offset": ["estimate-offset", files / "iso.csv", "--arm-length-cm", "40"],
            "simulate": ["simulate", "-o", tmp_path / "s.csv"]}[command]
    code, out, err = run([*argv, "--fs", fs], capsys)
    _one_line(code, err, 2, "--fs")
    assert out == "" and not list(tmp_path.iterdir())


# -- where outputs go -------------------------------------------------------------------------

def _file_outputs(files, value):
    return {"simulate -o": ["simulate", "-o", value],
            "estimate-offset -o": ["estimate-offset", files / "iso.csv", "--arm-length-cm", "40",
                                   "-o", value.replace(".csv", ".toml")],
            "estimate-offset --plot": ["estimate-offset", files / "iso.csv", "--arm-length-cm",
                                       "40", f"--plot={value.replace('.csv', '.png')}"],
            "compare --ladder": ["compare", files / "run.csv", "--ladder",
                                 value.replace(".csv", ".json")],
            "summarize -o": ["summarize", files / "corr", "--out", value]}


@pytest.mark.parametrize("target", sorted(_file_outputs(Path("."), "x.csv/")))
def test_a_file_output_named_as_a_folder_is_refused(files, tmp_path, capsys, target):
    argv = _file_outputs(files, str(tmp_path / "new.csv") + "/")[target]
    code, out, err = run(argv, capsys)
    _one_line(code, err, 2, "/: names a folder")
    assert list(tmp_path.iterdir()) == []


def _folder_outputs(files, out):
    return {"compare --report": ["compare", files / "run.csv", "--report", out],
            "diagnose --report": ["diagnose", files / "run.csv", "--steps", "1", "--report", out],
            "report -o": ["report", files / "run.csv", *RUN_OPTS, "-o", out],
            "calibrate-photo -o": ["calibrate-photo", PHOTO, "--arm-length-cm", "40", "-o", out],
            "apply -o DIR/": ["apply", files / "run.csv", *RUN_OPTS, "-o", f"{out}/"],
            "estimate-offset -o": ["estimate-offset", files / "iso.csv", "--arm-length-cm", "40",
                                   "-o", f"{out}/cal.toml"]}


def _under_a_file(tmp):
    (tmp / "file.txt").write_text("x")
    return tmp / "file.txt" / "rep"


def _a_file(tmp):
    (tmp / "file.txt").write_text("x")
    return tmp / "file.txt"


def _loop(tmp):
    (tmp / "a").symlink_to(tmp / "b")
    (tmp / "b").symlink_to(tmp / "a")
    return tmp / "a"


PLACES = {"under /proc": lambda tmp: Path("/proc/isocorrect-test-out"),
          "under a file": _under_a_file, "a file": _a_file, "link loop": _loop,
          "name too long": lambda tmp: tmp / ("r" * 300)}


@pytest.mark.parametrize("target", sorted(_folder_outputs(Path("."), "x")))
@pytest.mark.parametrize("place", sorted(PLACES))
def test_a_folder_output_that_cannot_be_made_is_one_line_before_the_work(
        files, tmp_path, capsys, target, place):
    out = PLACES[place](tmp_path)
    if place == "a file" and target in ("apply -o DIR/", "estimate-offset -o"):
        pytest.skip("names a file there")
    before = sorted(p.name for p in tmp_path.iterdir())
    code, stdout, err = run(_folder_outputs(files, out)[target], capsys)
    _one_line(code, err, 2 if place == "a file" else 1)
    assert stdout == "" and "method:" not in err  # refused before any fit
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# -- unreadable input -------------------------------------------------------------------------

def _unreadable_cli(args, cwd):
    """Run as a user who may not read the file (root reads anything: then as ``nobody``,
    through ``setpriv``)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    prefix = []
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root without setpriv: no user who cannot read the file")
        prefix = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
        probe = subprocess.run([*prefix, sys.executable, "-c", "import isocorrect.cli.main"],
                               env=env, capture_output=True, cwd=cwd)
        if probe.returncode != 0:
            pytest.skip("the user nobody cannot run this Python with isocorrect's dependencies "
                        "(a virtual environment in a private folder)")
    return subprocess.run([*prefix, sys.executable, "-m", "isocorrect", *map(str, args)],
                          env=env, capture_output=True, text=True, timeout=120, cwd=cwd)


@pytest.fixture
def locked(files):
    d = Path(tempfile.mkdtemp(prefix="isocorrect-locked-"))
    try:
        os.chmod(d, 0o777)
        for name in ("run.csv", "iso.csv"):
            shutil.copy(files / name, d / name)
            os.chmod(d / name, 0o644)
        shutil.copy(files / "run.csv", d / "locked.csv")
        os.chmod(d / "locked.csv", 0)
        yield d
    finally:
        shutil.rmtree(d, ignore_errors=True)


@pytest.mark.slow
@pytest.mark.parametrize("argv", [
    ["inspect", "locked.csv"], ["apply", "locked.csv", *RUN_OPTS, "-o", "o.csv"],
    ["compare", "locked.csv"], ["diagnose", "locked.csv"],
    ["estimate-offset", "locked.csv", "--arm-length-cm", "40"],
    ["report", "locked.csv", *RUN_OPTS, "-o", "rep"],
    ["apply", "run.csv", "--calibration", "locked.csv", "-o", "o.csv"],
], ids=lambda a: " ".join(a[:1] + a[-3:]))
def test_an_input_nobody_may_read_exits_1(locked, argv):
    res = _unreadable_cli(argv, locked)
    _one_line(res.returncode, res.stderr, 1, "locked.csv")
    assert "permission" in res.stderr.lower()
    assert not (locked / "o.csv").exists() and not (locked / "rep").exists()


# -- stdout and file-size limits ----------------------------------------------------------------

def _cli(args, *, stdout=None, limit=None, cwd=None):
    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "isocorrect", *map(str, args)], env=env,
                          stdout=stdout if stdout is not None else subprocess.PIPE,
                          stderr=subprocess.PIPE, timeout=120, cwd=cwd,
                          preexec_fn=set_limit if limit else None)


@pytest.mark.slow
@pytest.mark.parametrize("argv", [
    ["--version"], ["effects"], ["effects", "--json"], ["inspect", "{run}"],
    ["inspect", "{run}", "--json"], ["inspect", "{run}", "--show-personal"],
    ["compare", "{run}", "--json"], ["estimate-offset", "{iso}", "--arm-length-cm", "40"],
    ["estimate-offset", "{iso}", "--arm-length-cm", "40", "--json"],
    ["summarize", "{corr}", "-o", "{tmp}/s.csv"],
], ids=lambda a: " ".join(a[:1] + a[-1:]))
def test_stdout_that_cannot_take_the_output_is_one_line_naming_it(files, tmp_path, argv):
    fill = {"{run}": files / "run.csv", "{iso}": files / "iso.csv", "{corr}": files / "corr",
            "{tmp}": tmp_path}
    args = []
    for a in argv:
        for k, v in fill.items():
            a = a.replace(k, str(v))
        args.append(a)
    with open("/dev/full", "wb") as full:
        res = _cli(args, stdout=full)
    err = res.stderr.decode()
    assert res.returncode == 1, err
    assert err.splitlines()[-1] == "error: <stdout>: cannot write: no space left on the device"
    assert "Traceback" not in err and err.count("error:") == 1


@pytest.mark.slow
@pytest.mark.parametrize("argv,out", [
    (["summarize", "{corr}", "-o", "s.csv"], "s"),
    (["compare", "{run}", "--report", "rep"], "rep/"),
    (["report", "{run}", *RUN_OPTS, "-o", "rep"], "rep/"),
    (["calibrate-photo", str(PHOTO), "--arm-length-cm", "40", "-o", "rep"], "rep/"),
    (["estimate-offset", "{iso}", "--arm-length-cm", "40", "-o", "c.toml"], "c"),
    (["compare", "{run}", "--ladder", "l.json"], "l"),
], ids=lambda a: " ".join(a[:1] + a[-2:]) if isinstance(a, list) else a)
def test_a_file_size_limit_leaves_no_part_of_the_outputs(files, tmp_path, argv, out):
    args = [str(a).replace("{corr}", str(files / "corr")).replace("{run}", str(files / "run.csv"))
            .replace("{iso}", str(files / "iso.csv")) for a in argv]
    res = _cli(["-q", *args], limit=1, cwd=tmp_path)
    err = res.stderr.decode()
    _one_line(res.returncode, err, 1, "limit")
    left = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert left == [], left
