"""``isocorrect calibrate-photo``: the page file, and bad input (no browser needed)."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import pytest

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
PHOTO = ROOT / "sample_data" / "photo"


def test_writes_one_self_contained_page(tmp_path, capsys):
    out = tmp_path / "page"
    code, stdout, err = run(["calibrate-photo", PHOTO / "knee_effort.png", PHOTO / "knee_rest.png",
                             "--arm-length-cm", "38.5", "--out", out, "--side", "left",
                             "--joint", "ankle", "--alpha-deg", "-30", "--alpha-deg", "-80",
                             "--condition", "effort", "--condition", "rest"], capsys)
    assert code == 0, err
    page = Path(stdout.strip())
    assert page == out / "photo-calibration.html" and list(out.iterdir()) == [page]
    html = page.read_text()
    assert not re.search(r"(src|href)=\"(https?:)?//", html)
    assert "Content-Security-Policy" in html and "default-src 'none'" in html
    cfg = json.loads(re.search(r"var ISO_CONFIG = (\{.*?\});\n", html, re.S).group(1))
    assert cfg["arm_length_cm"] == 38.5 and cfg["side"] == "left" and cfg["joint"] == "ankle"
    assert [p["alpha_deg"] for p in cfg["photos"]] == [-30.0, -80.0]
    assert [p["condition"] for p in cfg["photos"]] == ["effort", "rest"]
    png = base64.b64decode(cfg["photos"][0]["data_url"].split(",", 1)[1])
    assert png == (PHOTO / "knee_effort.png").read_bytes()
    for key in ("knee", "ankle", "elbow", "shoulder"):
        assert "<svg" in cfg["help"]["joints"][key]["svg"]
    assert "IsoPoints" in html and "/*POINTS_JS*/" not in html and "/*CONFIG*/" not in html


@pytest.mark.parametrize("args, code, what", [
    (["--side", "top"], 2, "--side top"),
    (["--joint", "hip"], 2, "--joint hip"),
    (["--arm-length-cm", "0"], 2, "--arm-length-cm 0"),
    (["--alpha-deg", "1", "--alpha-deg", "2"], 2, "--alpha-deg given 2 times"),
    (["--condition", "sleeping"], 2, "--condition"),
])
def test_bad_options(tmp_path, capsys, args, code, what):
    base = ["calibrate-photo", PHOTO / "knee_effort.png", "--arm-length-cm", "40", "--out",
            tmp_path / "p"]
    got, _, err = run(base + args, capsys)
    assert got == code and what in err and "Traceback" not in err
    assert not (tmp_path / "p").exists()


def test_not_an_image_or_missing(tmp_path, capsys):
    bad = tmp_path / "notes.png"
    bad.write_text("hello")
    code, _, err = run(["calibrate-photo", bad, "--arm-length-cm", "40", "--out", tmp_path / "p"],
                       capsys)
    assert code == 1 and "notes.png: not a PNG" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(["calibrate-photo", tmp_path / "nope.jpg", "--arm-length-cm", "40",
                        "--out", tmp_path / "p"], capsys)
    assert code == 1 and "photo not found" in err
    assert not (tmp_path / "p").exists()


def test_subject_name_in_a_photo_name_is_not_copied(tmp_path, capsys):
    named = tmp_path / "Doe 10_38_18 AM 60 4 Right 10.png"
    named.write_bytes((PHOTO / "knee_rest.png").read_bytes())
    code, stdout, err = run(["calibrate-photo", named, "--arm-length-cm", "40", "--out",
                             tmp_path / "p"], capsys)
    assert code == 0, err
    html = Path(stdout.strip()).read_text()
    assert "Doe" not in html and "Doe" not in err
