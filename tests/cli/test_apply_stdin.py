"""`-` means standard input for `apply`, as for `inspect`."""

import subprocess
import sys

import pandas as pd
import pytest


@pytest.mark.slow
def test_apply_reads_stdin_and_writes_stdout(root, tmp_path):
    sample = (root / "sample_data" / "knee_60dps.csv").read_bytes()
    res = subprocess.run([sys.executable, "-m", "isocorrect", "-q", "apply", "-", "--E", "0.075",
                          "--phi-deg", "100", "--out", "-"], input=sample, capture_output=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr.decode()
    out = tmp_path / "o.csv"
    out.write_bytes(res.stdout)
    df = pd.read_csv(out, comment="#")
    truth = pd.read_csv(root / "sample_data" / "knee_60dps.csv", comment="#")
    assert len(df) == len(truth)
    # offset only: corrected = reading / V, V from the exact formula written out here
    import numpy as np
    u = np.deg2rad(truth.angle_deg) - np.deg2rad(100)
    V = (1 - 0.075 * np.cos(u)) / (1 - 2 * 0.075 * np.cos(u) + 0.075 ** 2)
    assert np.allclose(df.torque_corrected_nm, truth.torque_nm / V, atol=1e-4)


@pytest.mark.slow
def test_stdin_must_be_the_only_input(root):
    res = subprocess.run([sys.executable, "-m", "isocorrect", "apply", "-",
                          str(root / "sample_data" / "knee_60dps.csv"), "--E", "0.05",
                          "--phi-deg", "90"], input=b"", capture_output=True, timeout=120)
    assert res.returncode == 2 and b"only input" in res.stderr
