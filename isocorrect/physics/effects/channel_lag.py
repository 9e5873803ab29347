"""A time lag between the angle and torque channels (the vendors' filters delay
one against the other).

Formula
-------
The torque recorded at time t was produced with the arm where the angle
channel had it at t − τ: every term of the pad mechanics is evaluated at
α(t − τ), α̇(t − τ), α̈(t − τ) (linear interpolation between samples; the
first samples hold the first value), while the muscle torque and the
ergometer's gravity model are on the torque channel's clock. The inverse is
exact: the same shifted kinematics for the same samples. τ > 0: the torque
lags the angle.

Separable from E and φ? Yes, given both directions of motion: the shift is
α̇·τ, an angle error that changes sign with the direction and grows with
speed, where the offset is the same in both directions. Against friction
(also direction-dependent) it is separable by speed: a lag grows with α̇,
friction does not. Sets at two speeds separate them; isometric holds carry
no information about τ. See docs/catalogue.md.

Parameters
----------
channel_lag_s : τ, s (plausible −0.1…0.1).
"""

from __future__ import annotations

import numpy as np

from isocorrect.physics.effects.base import Effect, Parameter
from isocorrect.errors import ParameterError
from isocorrect.physics.kinematics import Kinematics


class ChannelLag(Effect):
    pointwise = False  # the torque at a sample is the reading of another (a time shift)
    name = "channel_lag"
    summary = "time lag τ of the torque channel behind the angle channel"
    parameters = (
        Parameter("channel_lag_s", "s", "delay of the torque channel behind the angle channel",
                  default=0.0, plausible=(-0.1, 0.1), bounds=(-0.5, 0.5), initial=0.005),
    )
    signature = ("torque_dir", "speed")
    identified_by = "sets at two or more speeds in both directions"
    needs_acceleration = True

    def kinematics(self, kin: Kinematics, params) -> Kinematics:
        lag = params["channel_lag_s"]
        if lag == 0.0 or not np.any(kin.alpha_dot_rad_s):
            return kin
        t = kin.time_s
        if t is None:
            raise ParameterError("channel_lag_s needs the samples' times", param="channel_lag_s",
                                 value=lag)
        ts = np.asarray(t, float) - lag
        return Kinematics(np.interp(ts, t, kin.alpha_rad), np.interp(ts, t, kin.alpha_dot_rad_s),
                          np.interp(ts, t, kin.alpha_ddot_rad_s2), t)
