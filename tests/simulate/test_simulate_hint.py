"""The command ``simulate`` suggests next corrects the file with the model that made it:
run exactly as printed, it recovers the simulated muscle torque to the noise."""

import shlex

import numpy as np
import pandas as pd

from _cli import run


def test_the_suggested_apply_command_recovers_the_truth(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(["simulate", "--effects", "offset,gravity,strap", "--set", "E=0.1",
                        "--set", "phi_deg=90", "--set", "limb_mass_kg=4.5",
                        "--set", "strap_k_n_per_m=500", "--noise-nm", "0.3", "--seed", "5",
                        "-o", "virtual.csv"], capsys)
    assert code == 0, err
    hint = next(ln for ln in err.splitlines() if ln.startswith("next: isocorrect apply"))
    args = shlex.split(hint[len("next: isocorrect "):].split("   (")[0])
    for must in ("--limb-mass-kg", "--effects", "strap_k_n_per_m=500"):
        assert must in " ".join(args), hint
    code, _, err = run(args, capsys)
    assert code == 0, err
    out = pd.read_csv(tmp_path / "out" / "virtual_corrected.csv", comment="#")
    truth = pd.read_csv(tmp_path / "virtual.csv", comment="#")["reference_torque_nm"]
    rms = float(np.sqrt(np.mean((out["torque_corrected_nm"] - truth) ** 2)))
    inside = np.mean((truth >= out["torque_lo_nm"]) & (truth <= out["torque_hi_nm"]))
    assert rms < 0.45  # the noise (0.3 N·m) divided by V, nothing systematic left
    assert 0.90 <= inside <= 0.99
