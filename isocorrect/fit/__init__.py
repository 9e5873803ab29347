"""Fitting model parameters to measurements.

- :mod:`isocorrect.fit.leastsq`: generic non-linear least squares of any model's
  free parameters against (muscle torque, reading) pairs, with a result object
  that reports values, uncertainties, correlations, AIC and BIC.
"""
