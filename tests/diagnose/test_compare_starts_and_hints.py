"""compare/diagnose: multi-start fits, fixed parameters from provenance, one floor
threshold, and the 'next:' hints. Truth is known: every run is simulated."""

import json
import shlex
from pathlib import Path

import pytest

import isocorrect as ic
from isocorrect import Model
from isocorrect.cli.main import main
from isocorrect.diagnose.compare import REACH_FACTOR, compare_model, recorded_parameters
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.physics.effects.registry import load_effect_file
from isocorrect.diagnose.run import load_run

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "docs" / "examples" / "moving_centre.py"


def _cli(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in args])
    out, err = capsys.readouterr()
    return exc.value.code, out, err


@pytest.fixture(scope="module")
def mc_csv(tmp_path_factory):
    """A moving-centre run (E = 0.1, φ = 90°, slope 0.06 /rad), written without provenance."""
    (mc,) = load_effect_file(PLUGIN)
    df = ic.simulate(["offset", mc()], params={"E": 0.1, "phi_deg": 90,
                                               "centre_slope_per_rad": 0.06},
                     protocol="isokinetic", speeds_dps=[60, 240], torques_nm=[5, 25], reps=4,
                     noise_nm=0.2, seed=1)
    path = tmp_path_factory.mktemp("mc") / "mc_run.csv"
    df.to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def readme_csv(tmp_path_factory):
    """The README's simulate command: strap fastened at its default angle, −45°."""
    path = tmp_path_factory.mktemp("readme") / "virtual.csv"
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--protocol", "isokinetic", "--range-deg", "-90", "0",
              "--speed-dps", "60", "--speed-dps", "180", "--torque-nm", "40", "--reps", "3",
              "--effects", "offset,gravity,strap", "--set", "E=0.1", "--set", "phi_deg=90",
              "--set", "limb_mass_kg=4.5", "--set", "strap_k_n_per_m=500", "--noise-nm", "0.3",
              "--lowpass-hz", "11", "--seed", "1", "-o", str(path)])
    assert exc.value.code == 0
    return path


# -- 1. compare's ladder fit finds the same minimum as diagnose ----------------------------

def test_compare_ladder_recovers_moving_centre(mc_csv, capsys):
    code, out, err = _cli(["compare", mc_csv, "--model", "offset", "--model",
                           "offset+moving_centre", "--effect-file", PLUGIN, "--json"], capsys)
    assert code == 0, err
    c = json.loads(out)["comparisons"][1]
    p = c["params"]
    for name, truth in (("E", 0.1), ("phi_deg", 90.0), ("centre_slope_per_rad", 0.06)):
        lo, hi = p[name]["ci95"]
        assert lo <= truth <= hi, (name, p[name])


def test_compare_single_model_recovers_moving_centre(mc_csv):
    (mc,) = load_effect_file(PLUGIN)
    run = load_run(mc_csv)
    c = compare_model(run, Model(["offset", mc]))
    assert c.fit.values["phi_deg"] == pytest.approx(90.0, abs=3.0)
    assert c.fit.values["centre_slope_per_rad"] == pytest.approx(0.06, abs=0.005)


# -- 2. fixed parameters come from the run's provenance -----------------------------------

def test_strap_angle_from_provenance(readme_csv, capsys):
    code, out, err = _cli(["compare", readme_csv, "--model", "offset+gravity+strap", "--json"],
                          capsys)
    assert code == 0, err
    c = json.loads(out)["comparisons"][0]
    assert c["fixed"]["strap_angle_deg"] == pytest.approx(-45.0)
    lo, hi = c["params"]["strap_k_n_per_m"]["ci95"]
    assert lo <= 500.0 <= hi
    lo, hi = c["params"]["limb_mass_kg"]["ci95"]
    assert lo <= 4.5 <= hi
    assert any("provenance" in n and "strap_angle_deg = -45" in n for n in c["notes"])
    assert c["guessed"] == []


def test_strap_angle_guessed_without_provenance_is_said(readme_csv, tmp_path):
    from isocorrect.io.write import sidecar_path

    assert sidecar_path(readme_csv).is_file()  # the provenance sits beside the table
    bare = tmp_path / "bare.csv"  # the table copied without it
    bare.write_bytes(readme_csv.read_bytes())
    run = load_run(bare)
    assert recorded_parameters(run) == {}
    c = compare_model(run, Model("offset+gravity+strap"))
    assert c.model.params["strap_angle_deg"] == pytest.approx(-90.0)  # the first angle
    assert c.guessed == ["strap_angle_deg"]
    assert any("first angle" in n and "guess" in n for n in c.notes)
    if c.reaches_floor:
        assert any("was guessed" in n for n in c.notes)


def test_only_a_simulation_provenance_fixes_parameters(readme_csv):
    run = load_run(readme_csv)
    assert recorded_parameters(run)["strap_angle_deg"] == -45.0
    run.session.provenance = {**run.session.provenance, "command": "apply"}
    run.session.provenance.pop("simulation")
    assert recorded_parameters(run) == {}


def test_user_set_beats_provenance(readme_csv):
    run = load_run(readme_csv)
    m = Model("offset+gravity+strap", strap_angle_deg=-60.0)
    c = compare_model(run, m, fixed=["strap_angle_deg"])
    assert c.model.params["strap_angle_deg"] == -60.0


# -- 3. one threshold for "reaches the floor" ------------------------------------------

@pytest.mark.slow
def test_signature_and_floor_verdict_agree(mc_csv):
    run = load_run(mc_csv)
    d = diagnose_run(run, Model("offset"))
    assert not d.explained
    for comp in [d.base, d.final] + [s.comparison for s in d.steps]:
        said_at_floor = any("at the noise floor" in w for w in comp.signature.words)
        assert said_at_floor == comp.reaches_floor
        assert comp.reaches_floor == (comp.rms_nm <= REACH_FACTOR * comp.noise.sd_nm)
    remains = [w for w in d.words if w.startswith("what remains")]
    assert remains and not any("nothing left" in w for w in remains)
    assert any("proportional to the torque level" in w for w in remains)


# -- 4. next: hints on stderr --------------------------------------------------------------

def test_compare_above_floor_suggests_diagnose(mc_csv, capsys):
    code, out, err = _cli(["compare", mc_csv, "--model", "offset"], capsys)
    assert code == 0
    hint = [ln for ln in err.splitlines() if ln.startswith("next:")]
    assert hint and "isocorrect diagnose" in hint[0]
    assert f"{shlex.quote(str(mc_csv))} --model offset" in hint[0]
    assert "next:" not in out


def test_diagnose_hint_is_a_working_apply_command(readme_csv, tmp_path, capsys):
    code, out, err = _cli(["diagnose", readme_csv, "--model", "offset+gravity"], capsys)
    assert code == 0, err
    hint = [ln for ln in err.splitlines() if ln.startswith("next: isocorrect apply SESSION")]
    assert hint, err
    argv = shlex.split(hint[0][len("next: isocorrect "):])
    assert "--effects" in argv and argv[argv.index("--effects") + 1] == "strap"
    sets = dict(argv[i + 1].split("=") for i, a in enumerate(argv) if a == "--set")
    assert float(sets["strap_angle_deg"]) == pytest.approx(-45.0)
    assert 350 < float(sets["strap_k_n_per_m"]) < 650
    # the hinted command runs: apply accepts every option it names
    argv[argv.index("SESSION")] = str(readme_csv)
    code, _, err = _cli([*argv, "--out", tmp_path / "corrected.csv"], capsys)
    assert code == 0, err
    assert (tmp_path / "corrected.csv").exists()


def test_interval_of_a_parameter_at_its_bound_stays_inside_it():
    # no limb weight in the data: the fitted mass sits at its bound 0 kg, and its interval
    # may not reach negative masses
    from isocorrect.diagnose.compare import compare_model, fit_params
    from isocorrect.diagnose.run import run_from_session
    from isocorrect.io.session import session_from_frame

    df = ic.simulate("offset", params=dict(E=0.08, phi_deg=100), speeds_dps=[60],
                     torques_nm=[20, 60], reps=3, noise_nm=0.3, seed=8)
    c = compare_model(run_from_session(session_from_frame(df)), Model("offset+gravity"))
    p = fit_params(c.fit)["limb_mass_kg"]
    assert p["value"] < 0.5
    assert p["ci95"][0] >= 0.0 and p["ci95"][1] > p["value"]
