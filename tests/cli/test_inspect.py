"""``isocorrect inspect``: output, JSON, exit codes, and no personal data by default."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from isocorrect.cli.main import main


def _run(args, capsys):
    with pytest.raises(SystemExit) as e:
        main(args)
    out, err = capsys.readouterr()
    return e.value.code, out, err


def test_inspect_simulated_json(tmp_path, capsys):
    p = tmp_path / "s.csv"
    code, _, _ = _run(["simulate", "-o", str(p), "--reps", "3"], capsys)
    assert code == 0
    code, out, err = _run(["inspect", str(p), "--json"], capsys)
    assert code == 0
    info = json.loads(out)
    assert info["dialect"] == "simulated" and info["repetitions"] == 3
    assert info["frame"]["name"] == "model"
    assert info["angle_model_deg"] == pytest.approx([-90, 0])
    code, out, _ = _run(["inspect", str(p), "--angle-frame", "knee"], capsys)
    assert code == 0 and "α = −angle" in out and "90" in out


def test_inspect_errors_exit_codes(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,angle_deg,torque_nm\n0,1,2\n0.1,x,3\n")
    code, out, err = _run(["inspect", str(bad)], capsys)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and f"{bad}:3:2:" in err and "Traceback" not in err
    code, _, err = _run(["inspect", str(tmp_path / "missing.csv")], capsys)
    assert code == 1 and "not found" in err
    ok = tmp_path / "ok.csv"
    ok.write_text("time_s,angle_deg,torque_nm\n0,1,2\n0.1,2,3\n")
    code, _, err = _run(["inspect", str(ok), "--angle-frame", "nonsense"], capsys)
    assert code == 2 and "unknown angle frame" in err
    code, _, err = _run(["inspect", str(ok), "--unit", "torque=furlong"], capsys)
    assert code == 2


def test_inspect_subprocess_stdin():
    data = b"time_s,angle_deg,torque_nm\n0,1,2\n0.1,2,3\n0.2,3,4\n"
    r = subprocess.run([sys.executable, "-m", "isocorrect", "inspect", "-", "--json"],
                       input=data, capture_output=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["samples"] == 3


def test_inspect_never_prints_contrex_subject_name(real_data, capsys):
    path = real_data / "contrex" / "CTM387.CTM"
    head = path.read_bytes().decode("cp1252").split("[data]")[0]
    personal = [ln.split("\t", 1)[1].strip() for ln in head.splitlines()
                if ln.startswith(("subject name first", "subject weight"))]
    name = personal[0]
    assert len(name) >= 2
    for extra in ([], ["--json"]):
        code, out, err = _run(["inspect", str(path), *extra], capsys)
        assert code == 0
        assert name not in out and name not in err
    code, out, _ = _run(["inspect", str(path), "--json", "--show-personal"], capsys)
    assert name in out  # the check above could fail: the name is reachable when asked


def test_inspect_not_verified_note(tmp_path, capsys):
    rows = "\n".join(" ".join(str(v) for v in (i * 5, i, 10, 1, 1, 0, 0, 0, 0, 0))
                     for i in range(10))
    p = tmp_path / "iso.txt"
    p.write_text("IsoMed 2000\n" + rows + "\n")
    code, out, _ = _run(["inspect", str(p)], capsys)
    assert code == 0 and "NOT VERIFIED" in out


def test_inspect_letter_is_not_a_table(tmp_path, capsys):
    p = tmp_path / "letter.txt"
    p.write_text("Dear colleague,\nplease find the session attached.\n")
    code, out, err = _run(["inspect", str(p)], capsys)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and str(p) in err and "no table of numbers found" in err


def test_inspect_preamble_not_header_and_not_printed(tmp_path, capsys):
    p = tmp_path / "pre.csv"
    p.write_text("Name: Jane Doe\nWeight: 72 kg\ntime_s,angle_deg,torque_nm\n"
                 + "".join(f"{i / 10},{i},{i % 4}\n" for i in range(20)))
    code, out, err = _run(["inspect", str(p), "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["samples"] == 20
    assert "Jane" not in out + err
