"""``--arm-length-cm`` on every command that needs an arm length: any command that builds a
model (takes effect parameters with ``--set``, an offset, or estimates one). On
``simulate`` it is the same as ``--set arm_length_m`` (the same file, byte for byte), and
giving both is a usage error."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer

from _cli import run
from isocorrect.cli.main import app

#: Options that mean a command works with the offset model (and so its lever arm).
MODEL_OPTIONS = {"--set", "--offset-cm", "--E", "--effects", "--calibration"}
#: Commands that estimate the offset themselves (they need the lever to turn E into cm).
ESTIMATORS = {"estimate-offset", "calibrate-photo"}


def _options():
    group = typer.main.get_command(app)
    return {name: {o for p in cmd.params for o in getattr(p, "opts", ())}
            for name, cmd in group.commands.items()}


def test_every_command_with_a_model_takes_arm_length_cm():
    opts = _options()
    needs = {c for c, o in opts.items() if o & MODEL_OPTIONS or c in ESTIMATORS}
    assert {"apply", "compare", "diagnose", "simulate", "report", "estimate-offset"} <= needs
    missing = sorted(c for c in needs if "--arm-length-cm" not in opts[c])
    assert missing == []
    # and the commands without a model have no use for it
    assert not {"effects", "summarize"} & needs


@pytest.mark.parametrize("arm_cm", [32.5, 47.0])
def test_simulate_arm_length_cm_is_set_arm_length_m(arm_cm, tmp_path, capsys):
    base = ["--quiet", "simulate", "--effects", "offset,strap", "--set", "E=0.06",
            "--set", "strap_k_n_per_m=500", "--reps", "1", "--noise-nm", "0.1", "--seed", "9"]
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    code, _, err = run([*base, "-o", a, "--arm-length-cm", f"{arm_cm:g}"], capsys)
    assert code == 0, err
    code, _, err = run([*base, "-o", b, "--set", f"arm_length_m={arm_cm / 100:g}"], capsys)
    assert code == 0, err
    assert a.read_bytes() == b.read_bytes()
    for f in (a, b):
        prov = json.loads(Path(f"{f}.provenance.json").read_text(encoding="utf-8"))
        assert prov["model"]["params"]["arm_length_m"] == pytest.approx(arm_cm / 100)


def test_simulate_refuses_the_arm_length_twice_or_non_positive(tmp_path, capsys):
    out = tmp_path / "c.csv"
    code, _, err = run(["simulate", "-o", out, "--arm-length-cm", "40",
                        "--set", "arm_length_m=0.4"], capsys)
    assert code == 2 and "once" in err and not out.exists()
    code, _, err = run(["simulate", "-o", out, "--arm-length-cm", "0"], capsys)
    assert code == 2 and "--arm-length-cm" in err and not out.exists()
