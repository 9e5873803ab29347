"""The plug-in API: loading user effects, checks, the moving-centre example."""

from pathlib import Path

import numpy as np
import pytest

from isocorrect import Kinematics, Model
from isocorrect.physics.effects.registry import load_effect_file, load_effects
from isocorrect.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "docs" / "examples" / "moving_centre.py"


def test_moving_centre_matches_finite_difference_of_beta():
    (cls,) = load_effect_file(PLUGIN)
    E, k, mid, phi = 0.1, 0.08, np.deg2rad(-45), np.deg2rad(90)
    a = np.linspace(-np.pi / 2, 0, 400)

    def beta(x):  # limb angle about the moved centre, paper Eq. 9 with E(α)
        e = E + k * (x - mid)
        return np.arctan2(np.sin(x) - e * np.sin(phi), np.cos(x) - e * np.cos(phi))

    h = 1e-6
    fd = (np.unwrap(beta(a + h)) - np.unwrap(beta(a - h))) / (2 * h)
    mod = __import__(cls.__module__)
    vm = mod.moving_centre_velocity_ratio(a, E, k, mid, phi)
    assert np.allclose(vm, fd, atol=1e-7)
    # the forward model: reading = C_m · V_m for an offset + moving centre
    m = Model(["offset", cls], E=E, phi_deg=90, centre_slope_per_rad=k, centre_mid_deg=-45)
    kin = Kinematics.static(a)
    assert np.allclose(m.forward(kin, 50.0), 50.0 * fd, atol=1e-5)


def test_inverse_by_fixed_point_iteration():
    (cls,) = load_effect_file(PLUGIN)
    m = Model(["offset", "gravity", cls], E=0.1, centre_slope_per_rad=0.05, limb_mass_kg=4)
    a = np.linspace(-1.5, 0, 50)
    kin = Kinematics(a, np.full(50, 1.0), np.zeros(50))
    cm = 30 + 10 * np.sin(3 * a)
    assert np.allclose(m.inverse(kin, m.forward(kin, cm)), cm, atol=1e-9)


def _write(tmp_path, text, name="eff.py"):
    p = tmp_path / name
    p.write_text(text)
    return p


HEADER = "from isocorrect.physics.effects.base import Effect, Parameter\n"


@pytest.mark.parametrize("body, words", [
    ("x = 1\n", "no subclass"),
    ("class A(Effect):\n    name = 'offset'\n    def reading_term(self, ctx): return 0.0\n"
     "    has_reading_term = True\n", "catalogue"),
    ("class A(Effect):\n    name = 'a'\n", "overrides no hook"),
    ("class A(Effect):\n    name = 'a'\n    def sensor(self, r, ctx): return 2 * r\n",
     "sensor_inverse"),
    ("class A(Effect):\n    name = 'a'\n    parameters = (Parameter('E', '1', 'x', 0, (0, 1)),)\n"
     "    has_reading_term = True\n    def reading_term(self, ctx): return 0.0\n", "already"),
    ("class A(Effect):\n    name = 'a'\n    has_reading_term = True\n"
     "    def reading_term(self, ctx): return 1 / 0\n", "ZeroDivisionError"),
    ("class A(Effect):\n    name = 'a'\n    has_reading_term = True\n"
     "    def reading_term(self, ctx): return np.nan\nimport numpy as np\n", "finite"),
])
def test_bad_plugins_give_one_clear_error(tmp_path, body, words):
    p = _write(tmp_path, HEADER + body)
    with pytest.raises(InputError) as exc:
        load_effect_file(p)
    msg = str(exc.value)
    assert words in msg and str(p) in msg and "\n" not in msg


def test_syntax_error_names_line(tmp_path):
    p = _write(tmp_path, HEADER + "def oops(:\n")
    with pytest.raises(InputError) as exc:
        load_effect_file(p)
    assert f"{p}:2" in str(exc.value)


def test_duplicate_effect_names(tmp_path):
    with pytest.raises(InputError):
        load_effects([PLUGIN, PLUGIN])


def test_cli_effect_file_compare(tmp_path, capsys):
    from isocorrect import SimulationSpec, simulate_session
    from isocorrect.cli.main import main
    import json

    (cls,) = load_effect_file(PLUGIN)
    truth = Model(["offset", cls], E=0.1, centre_slope_per_rad=0.05)
    df = simulate_session(truth, SimulationSpec(speeds_dps=[60], torques_nm=[20, 60], reps=3,
                                                noise_nm=0.2, seed=1))
    p = tmp_path / "mc.csv"
    df.to_csv(p, index=False)
    with pytest.raises(SystemExit) as exc:
        main(["compare", str(p), "--model", "offset+moving_centre", "--effect-file",
              str(PLUGIN), "--json"])
    out, err = capsys.readouterr()
    assert exc.value.code == 0, err
    c = json.loads(out)["comparisons"][0]
    assert c["reaches_noise_floor"]
    lo, hi = c["params"]["centre_slope_per_rad"]["ci95"]
    assert lo <= 0.05 <= hi


def test_a_plugin_needs_only_the_names_isocorrect_exports(root):
    """docs/plugins.md and its example import plug-in names from ``isocorrect`` alone, and
    those names are the library's own classes and functions."""
    import re

    import isocorrect
    from isocorrect.physics import geometry
    from isocorrect.physics.effects import base, registry

    text = (root / "docs" / "plugins.md").read_text(encoding="utf-8")
    example = (root / "docs" / "examples" / "moving_centre.py").read_text(encoding="utf-8")
    for src in (text, example):
        assert not re.search(r"from isocorrect\.physics\.effects[.\w]* import", src)
    for name in ("Effect", "Parameter", "Option", "Context"):
        assert getattr(isocorrect, name) is getattr(base, name)
    assert isocorrect.load_effect_file is registry.load_effect_file
    for name in ("limb_angle", "velocity_ratio", "lever"):
        assert getattr(isocorrect, name) is getattr(geometry, name)
