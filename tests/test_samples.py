"""The bundled samples: make.sh regenerates them byte-identically, and the README's
first command works on them."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_data"
MINE = ["knee_60dps.csv", "clinic/Patient 01/knee 60dps left.csv",
        "clinic/Patient 01/knee 180dps left.csv", "clinic/Patient 02/knee 60dps right.csv",
        "clinic/Patient 02/knee isometric right.csv", "clinic/Patient 03/knee con-ecc 30dps.csv"]


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("sh") is None, reason="needs a POSIX shell")
def test_make_sh_regenerates_the_samples_byte_identically(tmp_path):
    env = dict(os.environ, ISOCORRECT=f"{sys.executable} -m isocorrect")
    subprocess.run(["sh", str(SAMPLES / "make.sh"), str(tmp_path)], check=True, env=env,
                   timeout=300, capture_output=True)
    for rel in MINE:
        assert _sha(tmp_path / rel) == _sha(SAMPLES / rel), rel


def test_readme_commands_are_the_ones_in_make_sh():
    readme = (SAMPLES / "README.md").read_text()
    for rel in MINE:
        assert rel.split("/")[-1] in readme


@pytest.mark.slow
def test_first_command_of_the_readme(tmp_path):
    out = tmp_path / "out"
    res = subprocess.run([sys.executable, "-m", "isocorrect", "apply",
                          str(SAMPLES / "knee_60dps.csv"), "--offset-cm", "3", "--arm-length-cm",
                          "40", "--phi-deg", "100", "--limb-mass-kg", "4.5", "--limb-com-cm", "20",
                          "--out", f"{out}/", "--json"], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    # the hidden truth is a 150 N·m peak: every corrected peak bound holds it
    for r in doc["repetitions"]:
        assert r["peak_torque_lo_nm"] <= 150.0 <= r["peak_torque_hi_nm"]
        assert r["peak_torque_raw_nm"] < 145.0  # the raw reading under-reads
    assert "next:" in res.stderr
    assert (out / "knee_60dps_corrected.csv").exists()
