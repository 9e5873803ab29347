"""The bundled synthetic photos: reproducible, and the documented walk-through is what runs."""

from __future__ import annotations

import pytest

import subprocess
import sys
from pathlib import Path

import numpy as np

from _cli import run

ROOT = Path(__file__).resolve().parents[2]
PHOTO = ROOT / "sample_data" / "photo"


@pytest.mark.slow
def test_tool_regenerates_the_sample(tmp_path):
    import matplotlib.image as mpimg

    subprocess.run([sys.executable, str(ROOT / "tools" / "make_photo_sample.py"), str(tmp_path)],
                   check=True, capture_output=True, timeout=120)
    assert (tmp_path / "knee_points.toml").read_text() == (PHOTO / "knee_points.toml").read_text()
    for name in ("knee_rest.png", "knee_effort.png"):
        a, b = mpimg.imread(str(tmp_path / name)), mpimg.imread(str(PHOTO / name))
        assert a.shape == b.shape == (600, 800, 4)
        assert np.mean(np.any(a != b, axis=2)) < 1e-3, name  # same drawing (font hinting aside)
        assert (PHOTO / name).stat().st_size < 100_000


def test_docs_show_what_the_command_prints(capsys):
    code, out, err = run(["estimate-offset", "--method", "points", PHOTO / "knee_points.toml",
                          "--arm-length-cm", "40"], capsys)
    assert code == 0, err
    doc = (ROOT / "docs" / "photo-calibration.md").read_text()
    for line in out.strip().splitlines():
        assert line in doc, line
    assert (ROOT / "docs" / "images" / "photo-page.png").exists()
