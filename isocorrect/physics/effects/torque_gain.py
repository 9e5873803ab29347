"""A gain error of the torque sensor (its calibration is off by a factor).

Formula
-------
The torque channel records ``R = (1 + ε) R₀``, R₀ the reading a true sensor
would give; the exact inverse is ``R₀ = R / (1 + ε)``. The ergometer's own
weighing goes through the same sensor, so its gravity model is scaled too.

Separable from E and φ? Partly: (1 + ε)V ≈ 1 + ε + E cos(α − φ), so a gain
is a constant ratio where the offset is a ratio that varies with angle. Over
a range of 90–120° a constant is close to a cos(α − φ) pointing at the middle
of the range, and the fit trades ε against E. A known reference separates
them: a hanging weight (a known torque at several angles), or reference
torque holds at two or more angles far apart; with only a limb's weight, a
gain cannot be told from the limb's mass (both scale m·g·l_G). See
docs/catalogue.md.

Parameters
----------
torque_gain_error : ε, dimensionless (plausible −0.1…0.1; 0.03 is a 3 % over-reading).
"""

from __future__ import annotations

from isocorrect.physics.effects.base import Context, Effect, Parameter


class TorqueGain(Effect):
    name = "torque_gain"
    summary = "torque sensor gain error: reading = (1 + ε)·R₀"
    parameters = (
        Parameter("torque_gain_error", "1", "relative gain error ε of the torque sensor",
                  default=0.0, plausible=(-0.1, 0.1), bounds=(-0.5, 0.5), initial=0.01),
    )
    signature = ("torque",)
    identified_by = "a known reference: a hanging weight, or reference-torque holds at two or more angles far apart"

    def sensor(self, reading_nm, ctx: Context):
        return (1.0 + ctx.params["torque_gain_error"]) * reading_nm

    def sensor_inverse(self, recorded_nm, ctx: Context):
        return recorded_nm / (1.0 + ctx.params["torque_gain_error"])

    def sensor_slope(self, reading_nm, ctx: Context):
        """∂R/∂R₀ = 1 + ε."""
        return 1.0 + ctx.params["torque_gain_error"]

    def sensor_derivative(self, reading_nm, ctx: Context, name: str):
        """∂R/∂ε = R₀; nothing else moves it."""
        return reading_nm if name == "torque_gain_error" else 0.0
