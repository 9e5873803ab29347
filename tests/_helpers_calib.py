"""Small simulated calibration runs for the calibration tests."""

from __future__ import annotations

import numpy as np

from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

TRUE = dict(E=0.08, phi_deg=110.0, arm_length_m=0.4)


def iso_run(model=None, **kw):
    """A small isometric reference run (6 angles over −90…0°, 1 s holds, 100 Hz)."""
    base = dict(protocol="isometric", range_deg=(-90.0, 0.0), n_angles=6, torques_nm=[30.0],
                reps=1, fs_hz=100.0, noise_nm=0.3, hold_s=1.0, rise_s=0.3, rest_s=0.2, seed=0)
    base.update(kw)
    return simulate_session(model or Model("offset", **TRUE), SimulationSpec(**base))


def session(df):
    return session_from_frame(df)


def gravity_run(seed=0, range_deg=(-90.0, 0.0), noise_nm=0.3, mass=4.5, com=0.2, **kw):
    """A slow passive sweep (10 °/s), gravity correction off."""
    model = Model("offset+gravity", **TRUE, limb_mass_kg=mass, limb_com_m=com,
                  gravity_model="none")
    spec = dict(protocol="passive", range_deg=range_deg, speeds_dps=[10.0], reps=2,
                fs_hz=100.0, noise_nm=noise_nm, seed=seed)
    spec.update(kw)
    return simulate_session(model, SimulationSpec(**spec))


def with_limb_noise(df, sd_deg, seed=0):
    out = df.copy()
    rng = np.random.default_rng(seed)
    out["limb_angle_deg"] = out["limb_angle_deg"] + rng.normal(0, sd_deg, len(out))
    return out
