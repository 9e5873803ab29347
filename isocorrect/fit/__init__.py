"""Fitting model parameters to measurements.

- :mod:`isocorrect.fit.leastsq`: generic non-linear least squares of any model's
  free parameters against (muscle torque, reading) pairs, with a result object
  that reports values, uncertainties, correlations, AIC and BIC; the multi-start solver.
- :mod:`isocorrect.fit.covariance`: effective-sample-size covariance and the
  moving-block bootstrap, for residuals correlated in time.
"""
