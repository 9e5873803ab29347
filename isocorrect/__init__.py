"""isocorrect: correct dynamometer torque for joint-axis offset and related effects.

The public Python API is re-exported here lazily so that ``import isocorrect``
(and the command-line start-up) stays fast.

>>> import isocorrect as ic
>>> model = ic.Model(["offset"], E=0.10, phi_deg=90, arm_length_m=0.40)
"""

from __future__ import annotations

__version__ = "0.2.0.dev0"

_LAZY = {
    "Model": "isocorrect.physics.model",
    "Kinematics": "isocorrect.physics.kinematics",
    "Geometry": "isocorrect.physics.geometry",
    "geometry": "isocorrect.physics.geometry",
    "effects": "isocorrect.physics.effects",
    "simulate": "isocorrect.physics.simulation",
    "simulate_session": "isocorrect.physics.simulation",
    "SimulationSpec": "isocorrect.physics.simulation",
    "catalogue": "isocorrect.physics.effects",
    # what a plug-in effect needs (docs/plugins.md): the base class, its parameters and
    # options, the context of a call, and the exact geometry
    "Effect": "isocorrect.physics.effects.base",
    "Parameter": "isocorrect.physics.effects.base",
    "Option": "isocorrect.physics.effects.base",
    "Context": "isocorrect.physics.effects.base",
    "load_effect_file": "isocorrect.physics.effects.registry",
    "limb_angle": "isocorrect.physics.geometry",
    "velocity_ratio": "isocorrect.physics.geometry",
    "lever": "isocorrect.physics.geometry",
    "read_session": "isocorrect.io.readers",
    "Session": "isocorrect.io.session",
    "correct_session": "isocorrect.correct.pipeline",
    "Uncertainty": "isocorrect.correct.uncertainty",
    "estimate_offset": "isocorrect.calibrate.estimate",
    "load_calibration": "isocorrect.calibrate.schema",
    "fit_model": "isocorrect.fit.leastsq",
    "IsocorrectError": "isocorrect.errors",
    "ParameterError": "isocorrect.errors",
    "InputError": "isocorrect.errors",
}

_MODULES = {"geometry", "effects"}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        module = importlib.import_module(_LAZY[name])
        return module if name in _MODULES else getattr(module, name)
    raise AttributeError(f"module 'isocorrect' has no attribute {name!r}")
