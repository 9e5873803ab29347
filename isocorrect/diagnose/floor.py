"""The noise floor a model makes: the reading's noise and the noise the model's own inputs
inject (an acceleration differentiated from a noisy velocity). See docs/uncertainty.md.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from isocorrect.correct.uncertainty import input_acceleration_variance
from isocorrect.diagnose.compare import Comparison
from isocorrect.diagnose.run import Run
from isocorrect.signal.derivative import derivative_window


def with_input_noise(run: Run, comp: Comparison) -> tuple[Comparison, list[str]]:
    """``comp`` with the noise floor its own model makes: the reading's noise and the noise
    the model's inputs inject (α̈ differentiated from a noisy velocity, its truncation at
    short ramps: :func:`isocorrect.correct.uncertainty.input_acceleration_variance`).

    The floor becomes √(σ² + mean (∂F/∂α̈)² s_α̈²); the whiteness test's decimation is at
    least the derivative's window (the noise it injects is correlated over it). A model
    without α̈ (or an exact one) is returned as it is.

    Returns
    -------
    (Comparison, list of str)
        The comparison, and the words saying what the floor now holds (none if unchanged).
    """
    var = input_acceleration_variance(comp.model, run.kin, run.reference_nm)
    extra = float(np.mean(var)) if np.ndim(var) else float(var)
    if not extra > 0:
        return comp, []
    nf = comp.noise
    t = run.kin.time_s
    step = float(np.median(np.diff(t))) if t is not None and len(t) > 1 else 0.0
    lag = max(int(nf.decorrelation_lag), derivative_window(1.0 / step) if step > 0 else 1)
    sd = math.sqrt(nf.sd_nm ** 2 + extra)
    floor = replace(nf, sd_nm=sd, decorrelation_lag=lag,
                    note=f"{nf.note}; with the noise the model's acceleration input carries "
                         f"({math.sqrt(extra):.3g} N·m RMS)")
    words = [f"{comp.model.spec}: its noise floor is {sd:.3g} N·m: the reading's "
             f"{nf.sd_nm:.3g} N·m and {math.sqrt(extra):.3g} N·m the acceleration it takes "
             f"carries (differentiated from the velocity), in quadrature"]
    return replace(comp, noise=floor), words


__all__ = ["with_input_noise"]
