"""A zero error of the angle encoder: the recorded angle is off by δ.

Formula
-------
The arm is at ``α = α_rec − δ`` when the channel records α_rec; every term
of the pad mechanics is evaluated at α, except the ergometer's own gravity
model, which the machine computes from α_rec. The inverse is exact: the same
α for the same samples.

Separable from E and φ? Not from the offset alone: V(α_rec − δ; φ) =
V(α_rec; φ + δ), so δ only relabels φ (and the corrected torque is the same).
The limb's weight separates it: the limb hangs at the true angle while the
ergometer subtracts its weight at the recorded one, which leaves
m·g·l_G (cos(α − δ) − cos α) ≈ m·g·l_G·δ·sin α, independent of the torque
level. So a run with the limb on the pad at rest over a wide range (a passive
sweep, gravity correction off), or a hold with the arm level against a
spirit level, separates δ. See docs/catalogue.md.

Parameters
----------
angle_zero_deg : δ, deg (plausible −10…10).
"""

from __future__ import annotations

from isocorrect.physics.effects.base import Effect, Parameter
from isocorrect.physics.kinematics import Kinematics
from isocorrect.units import DEG


class AngleZero(Effect):
    name = "angle_zero"
    summary = "angle encoder zero error: arm at α_rec − δ"
    parameters = (
        Parameter("angle_zero_deg", "deg", "zero error δ of the angle encoder",
                  default=0.0, plausible=(-10.0, 10.0), bounds=(-45.0, 45.0), initial=0.5),
    )
    signature = ("constant", "torque")
    identified_by = "a passive sweep with the limb on the pad, or a hold with the arm set level with a spirit level"

    def kinematics(self, kin: Kinematics, params) -> Kinematics:
        d = params["angle_zero_deg"] * DEG
        if d == 0.0:
            return kin
        return Kinematics(kin.alpha_rad - d, kin.alpha_dot_rad_s, kin.alpha_ddot_rad_s2,
                          kin.time_s)
