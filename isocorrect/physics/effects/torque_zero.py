"""A zero offset of the torque sensor (the channel reads b at no torque).

Formula
-------
``R = R₀ + b``; exact inverse ``R₀ = R − b``.

Separable from E and φ? Yes, when the run has torque at more than one level
(or rests between contractions): b is the same at every torque level, the
offset's term grows with it. Against a limb weight a constant is separable
only through the weight's angle shape (cos α), i.e. over a wide range of
motion; a rest at two angles far apart (or with the limb off the pad)
separates them. See docs/catalogue.md.

Parameters
----------
torque_zero_nm : b, N·m (plausible −5…5).
"""

from __future__ import annotations

from isocorrect.physics.effects.base import Context, Effect, Parameter


class TorqueZero(Effect):
    name = "torque_zero"
    summary = "torque sensor zero offset: reading = R₀ + b"
    parameters = (
        Parameter("torque_zero_nm", "N·m", "what the torque channel reads at no torque",
                  default=0.0, plausible=(-5.0, 5.0), bounds=(-100.0, 100.0)),
    )
    signature = ("constant",)
    identified_by = "rests (no torque) at two or more angles far apart"

    def sensor(self, reading_nm, ctx: Context):
        return reading_nm + ctx.params["torque_zero_nm"]

    def sensor_inverse(self, recorded_nm, ctx: Context):
        return recorded_nm - ctx.params["torque_zero_nm"]

    def sensor_slope(self, reading_nm, ctx: Context):
        """∂R/∂R₀ = 1."""
        return 1.0

    def sensor_derivative(self, reading_nm, ctx: Context, name: str):
        """∂R/∂b = 1; nothing else moves it."""
        return 1.0 if name == "torque_zero_nm" else 0.0
