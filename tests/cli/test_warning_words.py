"""The library's warnings and notes name Python keywords in backticks (```noise_nm```); each
command shows them as its own options (``--noise-nm``) on stderr, in ``--json`` and in the
reports it writes, while the provenance the library writes into output files keeps the
library's words."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from _cli import run, short_run as _short
from isocorrect.calibrate.estimate import estimate_offset
from isocorrect.correct import correct_file
from isocorrect.correct.settings import settings_from_values
from isocorrect.io.readers import read_session
from isocorrect.io.session import session_from_frame
from isocorrect.io.write import write_table
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

#: An option, as the command line names one.
OPTION = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


def _noise_warning(lines) -> str:
    return next(w for w in lines if "sensor noise not estimated" in w)


# -- apply ----------------------------------------------------------------------------------

def test_python_caller_is_told_the_keyword(tmp_path):
    res = correct_file(_short(tmp_path), settings_from_values(E=0.05, phi_deg=90.0))
    w = _noise_warning(res.summary["warnings"])
    assert w.endswith("give `noise_nm` to include it") and not OPTION.search(w)
    assert res.summary["uncertainty"]["noise_source"].endswith("give `noise_nm`")
    for text in res.summary["warnings"] + res.summary["notes"] + [res.summary["bounds_scope"]]:
        assert not OPTION.search(text), text


def test_apply_says_its_option_on_stderr_and_in_json(tmp_path, capsys):
    f = _short(tmp_path)
    code, out, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--json"], capsys)
    assert code == 0, err
    lines = err.splitlines()
    w = _noise_warning(lines)
    assert w.startswith("warning: ") and w.endswith("give --noise-nm to include it"), err
    assert "`" not in err, err
    doc = json.loads(out)
    assert _noise_warning(doc["warnings"]).endswith("give --noise-nm to include it")
    assert doc["uncertainty"]["noise_source"].endswith("give --noise-nm")
    assert "--E-sd" in doc["bounds_scope"] and "`" not in doc["bounds_scope"]
    # the provenance is the record of the output files: the library's words
    assert _noise_warning(doc["provenance"]["warnings"]).endswith("give `noise_nm` to include it")


def test_apply_output_files_keep_the_library_words(tmp_path, capsys):
    f = _short(tmp_path)
    out = tmp_path / "out"
    code, _, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--out", f"{out}/"],
                       capsys)
    assert code == 0, err
    assert "give --noise-nm to include it" in err
    written = "".join(p.read_text(encoding="utf-8", errors="replace")
                      for p in sorted(out.iterdir()) if p.suffix in (".csv", ".json"))
    assert "give `noise_nm` to include it" in written
    assert "give --noise-nm" not in written


def test_a_batch_says_each_files_warning_with_the_option(tmp_path, capsys):
    inp = tmp_path / "in"
    inp.mkdir()
    for k in (1, 2):
        _short(tmp_path).rename(inp / f"short{k}.csv")
    code, out, err = run(["apply", inp, "--E", "0.05", "--phi-deg", "90", "--out",
                          tmp_path / "out", "--json"], capsys)
    assert code == 0, err
    said = [ln for ln in err.splitlines() if "sensor noise not estimated" in ln]
    assert said and all(ln.endswith("give --noise-nm to include it") for ln in said), err
    doc = json.loads(out)
    for f in doc["files"]:
        assert _noise_warning(f["warnings"]).endswith("give --noise-nm to include it")


def test_implausible_value_is_said_as_typed(capsys):
    sample = Path(__file__).resolve().parents[2] / "sample_data" / "knee_60dps.csv"
    code, _, err = run(["apply", sample, "--E", "0.075", "--phi-deg", "100", "--effects",
                        "strap", "--set", "strap_k_n_per_m=50000"], capsys)
    assert code == 0, err
    assert "warning: --set strap_k_n_per_m=50000 is outside the plausible" in err
    settings = settings_from_values(E=0.075, phi_deg=100.0, effects=["strap"],
                                    params={"strap_k_n_per_m": 50000.0})
    w = next(x for x in correct_file(sample, settings).summary["warnings"] if "strap" in x)
    assert w.startswith("`strap_k_n_per_m`=50000 is outside the plausible")


def test_report_pages_say_the_option(tmp_path, capsys):
    code, out, err = run(["report", _short(tmp_path), "--E", "0.05", "--phi-deg", "90",
                          "--out", tmp_path / "rep"], capsys)
    assert code == 0, err
    page = Path(out.strip().splitlines()[0]).read_text(encoding="utf-8")
    assert "give --noise-nm to include it" in page
    assert "give `noise_nm`" not in page.split("<pre")[0]  # (the provenance is as recorded)


# -- reading: inspect ------------------------------------------------------------------------

def test_inspect_says_the_readers_option(tmp_path, capsys):
    p = tmp_path / "radians.csv"
    t = np.arange(300) / 100.0
    p.write_text("time,angle,velocity,torque\n" + "".join(
        f"{a:.3f},{b:.4f},0.5,{20 + k % 7}\n"
        for k, (a, b) in enumerate(zip(t, np.linspace(-1.2, 0.2, 300)))))
    lib = [w for w in read_session(p).warnings if "radians" in w]
    assert lib and "`units` angle=rad" in lib[0] and not OPTION.search(lib[0])
    code, out, err = run(["inspect", p], capsys)
    assert code == 0, err
    assert "is it in radians? (--unit angle=rad)" in out and "`" not in out
    code, out, err = run(["inspect", p, "--json"], capsys)
    assert any(w.endswith("(--unit angle=rad)") for w in json.loads(out)["warnings"])


# -- estimate-offset --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def holds():
    model = Model("offset+gravity", E=0.075, phi_deg=100.0, arm_length_m=0.4,
                  limb_mass_kg=4.5, limb_com_m=0.2, gravity_model="perfect")
    return simulate_session(model, SimulationSpec(
        protocol="isometric", range_deg=(-80.0, -10.0), n_angles=5, torques_nm=[100.0],
        reps=1, fs_hz=100.0, noise_nm=0.5, lowpass_hz=20.0, hold_s=1.0, rise_s=0.3,
        rest_s=0.2, seed=0))


def test_estimate_offset_names_the_limb_keywords_and_options(tmp_path, holds, capsys):
    est = estimate_offset([session_from_frame(holds)], method="reference", arm_length_m=0.4)
    lib = [w for w in est.warnings + est.notes if "limb" in w and "`limb_mass_kg`" in w]
    assert lib and all("`limb_com_m`" in w or "(no `limb_mass_kg`)" in w for w in lib)
    assert not any(OPTION.search(w) for w in est.warnings + est.notes + est.problems)
    p = tmp_path / "holds.csv"
    write_table(holds, p, {"command": "test"})
    code, out, err = run(["estimate-offset", p, "--arm-length-cm", "40", "--json"], capsys)
    assert code == 0, err
    said = [ln for ln in err.splitlines() if "--limb-mass-kg" in ln]
    assert said and any("--limb-com-cm" in ln for ln in said), err
    assert "`" not in err
    doc = json.loads(out)
    assert any("--limb-mass-kg" in w for w in doc["warnings"] + doc["notes"])


def test_estimate_offset_errors_give_its_option_in_its_unit(tmp_path, holds, capsys):
    p = tmp_path / "holds.csv"
    write_table(holds, p, {"command": "test"})
    code, _, err = run(["estimate-offset", p, "--arm-length-cm", "40", "--limb-mass-kg", "4",
                        "--limb-com-cm", "-20"], capsys)
    assert code == 2
    assert err == "error: --limb-com-cm -20: the limb's centre of mass must be positive\n"
    from isocorrect.calibrate.checks import check_gravity_options
    from isocorrect.errors import UsageError

    with pytest.raises(UsageError) as ei:
        check_gravity_options(limb_mass_kg=4.0)
    assert str(ei.value).startswith("`limb_mass_kg` and `limb_com_m` go together")
    assert ei.value.param == "limb_com_m"
