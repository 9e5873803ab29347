"""Fit a model to a run with a reference and say where it fails.

The run must carry a reference: the known muscle torque C_m (phantom,
calibration mass, second sensor, or a simulation) or the true limb angle β.

With a reference torque the free parameters θ minimise
Σ (forward(θ; C_m) − R)² (:func:`isocorrect.fit.leastsq.fit_model`); with
only a limb angle, the geometry E, φ minimise Σ (β(α; θ) − β_measured)².

Which parameters are free: each effect's ``free_parameters``
(:mod:`isocorrect.physics.effects`, docs/catalogue.md), unless the user fixed them;
e.g. E and φ of the offset (not the arm length, the lever the user gave),
only m of the limb's weight (m·l_G is what a run identifies). A fixed
parameter only the run can suggest (the strap's fastening angle) takes the
effect's guess (``Effect.fixed_guesses``) unless set or recorded.

Every other parameter stays fixed: at the value the user set, else at the
value recorded in the run's provenance when an isocorrect simulation made
the run (``provenance["model"]["params"]``), else at its default.

Starts: a nonlinear fit of E, φ with other effects can settle in a wrong
minimum (the other effect absorbs part of the offset). Every fit starts from
each effect's ``start(run)`` (the offset's: the linear estimate), from its
``alternative_starts`` (φ a quarter turn either side and half a turn away)
and, when given, from a previous fit (the model one rung down the ladder);
the lowest cost wins (:func:`fit_starts`).

Where it fails: the residual (model − measured) is averaged per cell of
direction (con/ecc/iso) × speed × torque level × angle bin, and cells whose
mean is both far from zero against its own uncertainty (|mean| > 3 SE, SE
from the noise floor and the noise correlation time) and larger than half
the noise floor are named in words, worst first.

Whiteness: the Ljung–Box statistic Q = n(n+2) Σ_{k=1..h} ρ_k² / (n − k) of
the residual decimated to nearly independent samples (every
``decorrelation_lag``-th sample of the noise), compared with χ²(h).

References
----------
Ljung, G. M., Box, G. E. P. (1978). On a measure of lack of fit in time
series models. Biometrika 65, 297–303.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy.special import chdtrc

from isocorrect.diagnose.noise import REACH_FACTOR, NoiseFloor, at_noise_floor, estimate_noise_floor
from isocorrect.diagnose.run import Run
from isocorrect.diagnose.signatures import describe_residual
from isocorrect.errors import InputError, ParameterError
from isocorrect.fit.covariance import Z95
from isocorrect.fit.leastsq import FitResult, fit_model, information_criteria
from isocorrect.messages import Message, note
from isocorrect.physics.model import Model
from isocorrect.units import DEG

#: Words for the direction labels.
DIRECTION_WORDS = {"con": "concentric", "ecc": "eccentric", "iso": "isometric",
                   "passive": "passive", "rest": "at rest", "moving": "moving"}

def effect_free_parameters(effect) -> tuple[str, ...]:
    """Names of the parameters a fit frees for ``effect``: its ``free_parameters``."""
    return tuple(effect.free_parameters)


def free_parameters(model: Model, fixed: Sequence[str] = (), extra: Sequence[str] = ()) -> list[str]:
    """Free parameters of ``model`` (see the module table), minus ``fixed``, plus ``extra``."""
    out: list[str] = []
    for e in model.effects:
        for name in effect_free_parameters(e):
            if name not in fixed and name not in out:
                out.append(name)
    specs = model.parameter_specs()
    for name in extra:
        if name not in specs:
            raise ParameterError(f"`extra_free` {name}: not a parameter of {model.spec} "
                                 f"(parameters: {', '.join(specs)})")
        if name not in out:
            out.append(name)
    return out


def recorded_parameters(run: Run) -> dict[str, Any]:
    """Parameter values recorded by the isocorrect simulation that made ``run``.

    A file written by ``isocorrect simulate`` (or a frame from
    :func:`isocorrect.simulate`) carries its model in its provenance,
    ``provenance["model"]["params"]``. Any other run gives an empty dict.
    """
    prov = getattr(run.session, "provenance", None) or {}
    if not isinstance(prov, dict):
        return {}
    if prov.get("command") != "simulate" and "simulation" not in prov:
        return {}
    params = (prov.get("model") or {}).get("params") if isinstance(prov.get("model"), dict) \
        else None
    return dict(params) if isinstance(params, dict) else {}


def prepare_fixed(model: Model, run: Run, user_set: Sequence[str] = ()
                  ) -> tuple[Model, list[str], list[str]]:
    """Fix the parameters a fit cannot or should not free.

    Fixed parameters the user did not set take the value the run's
    provenance records (:func:`recorded_parameters`); the strap's fastening
    angle, when not recorded, is guessed as the run's first angle.

    Returns
    -------
    model : Model
    notes : list of str
        What was fixed, and from where.
    guessed : list of str
        Names of fixed parameters whose value is a guess.
    """
    notes: list[str] = []
    guessed: list[str] = []
    recorded = recorded_parameters(run)
    fitted = set(free_parameters(model))
    take = {}
    for name, value in recorded.items():
        if (name in model.params and name not in user_set and name not in fitted
                and value is not None):
            if isinstance(value, list):
                value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
            take[name] = value
    if take:
        try:
            trial = model.with_params(**take)
        except (ParameterError, TypeError, ValueError):
            trial = None
        if trial is not None:
            guessable = {k for e in model.effects for k in e.fixed_guesses(
                dict(model.params), run)[0]}
            changed = [k for k, v in take.items() if v != model.params[k] or k in guessable]
            model = trial
            if changed:
                notes.append(note("diagnose.fixed_from_provenance",
                                  "fixed from the run's provenance (the simulation that made "
                                  "it): " + ", ".join(f"{k} = {_fmt_value(take[k])}"
                                                      for k in changed),
                                  value={k: take[k] for k in changed}))
    for e in model.effects:
        guess, why = e.fixed_guesses(dict(model.params), run)
        guess = {k: v for k, v in guess.items() if k not in user_set and k not in take}
        if guess:
            model = model.with_params(**guess)
            guessed.extend(guess)
            notes.append(why if isinstance(why, Message) else
                         note("diagnose.fixed_guess", why, value=guess))
    for n in (e.fit_note(dict(model.params)) for e in model.effects):
        if n:  # an effect's own words (a plug-in's string too) as a note
            notes.append(n if isinstance(n, Message) else note("diagnose.effect_note", n))
    return model, notes, guessed


def _fmt_value(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def prepare_model(model: Model, run: Run, user_set: Sequence[str] = ()) -> tuple[Model, list[str]]:
    """Fix the parameters a fit cannot or should not free; return the notes saying so.

    See :func:`prepare_fixed` (which also names the guessed ones).
    """
    model, notes, _ = prepare_fixed(model, run, user_set)
    return model, notes


def fit_starts(run: Run, model: Model, free: Sequence[str],
               previous: dict[str, float] | None = None) -> list[dict[str, float]]:
    """Starting points for fitting ``free`` parameters of ``model`` to ``run``.

    Each free parameter starts at ``previous`` (an earlier fit's values, e.g.
    the model one rung down the ladder) when it has it, else at its value in
    ``model`` when the user or the run set one, else at its effect's
    ``start(run)``. An effect whose free parameters are all free and that has
    ``alternative_starts`` (the offset: several minima in φ) adds starts: the
    previous fit's values, its ``start(run)``, then the alternatives.

    Returns
    -------
    list of dict
    """
    specs = model.parameter_specs()
    by_effect = {e.name: e.start(run) for e in model.effects
                 if any(n in free for n in e.free_parameters)}
    effect_start = {k: v for st in by_effect.values() for k, v in st.items()}
    base: dict[str, float] = {}
    for name in free:
        if previous is not None and name in previous:
            base[name] = float(previous[name])
            continue
        cur = float(model.params[name])
        base[name] = cur if cur != specs[name].default else float(
            effect_start.get(name, specs[name].start))
    starts = [base]
    for e in model.effects:
        own = tuple(e.free_parameters)
        if not own or any(n not in free for n in own):
            continue
        start = by_effect[e.name]
        prev = ({n: float(previous[n]) for n in own}
                if previous is not None and all(n in previous for n in own) else None)
        alts = e.alternative_starts(prev or start, start)
        if not alts:
            continue
        points = ([prev] if prev else []) + [start] + alts
        starts = [{**s, **pt} for s in starts for pt in points]
    return starts


def fit_run(run: Run, model: Model, free: Sequence[str], *, n_eff: float | None = None,
            starts: Sequence[dict[str, float]] | None = None,
            previous: dict[str, float] | None = None, warm_up: bool = False,
            thorough: bool = False):
    """Fit ``free`` parameters of ``model`` to ``run`` (against its reference torque).

    Parameters
    ----------
    starts : sequence of dict, optional
        Starting points; default :func:`fit_starts` (with ``previous``).
    previous : dict, optional
        An earlier fit's values, used as one more start.
    warm_up, thorough : bool
        As :func:`isocorrect.fit.leastsq.fit_model`.

    Returns
    -------
    FitResult
        From :func:`isocorrect.fit.leastsq.fit_model`.

    Raises
    ------
    InputError
        If the run has no reference torque.
    """
    if run.reference_nm is None:
        raise InputError("the run has no reference torque (reference_torque_nm): compare needs "
                         "the true muscle torque, or use a limb-angle channel", path=run.source)
    if not free:
        free = []
    if starts is None and free:
        starts = fit_starts(run, model, free, previous)
    if not free:
        res = model.forward(run.kin, run.reference_nm) - run.reading_nm
        rss = float(np.dot(res, res))
        ne = float(n_eff or res.size)
        aic, bic = information_criteria(rss, ne, 0, res.size)
        return FitResult(model=model, free=[], values={}, stderr={}, covariance=np.zeros((0, 0)),
                         correlation=np.zeros((0, 0)), residuals_nm=res,
                         rms_nm=math.sqrt(rss / res.size), n=res.size, n_eff=ne, aic=aic,
                         bic=bic, success=True, message="nothing to fit", nfev=1)
    fit = fit_model(model, run.kin, run.reference_nm, run.reading_nm, list(free),
                    starts=starts, n_eff=n_eff, bounds=finite_bounds(model, free),
                    warm_up=warm_up, thorough=thorough)
    return wrap_phi(fit)


def wrap_phi(fit):
    """Report φ in (−180°, 180°] (the fit may wander by whole turns)."""
    if "phi_deg" not in fit.values:
        return fit
    v = fit.values["phi_deg"]
    w = (v + 180.0) % 360.0 - 180.0
    if w == -180.0:
        w = 180.0
    if w != v:
        fit.values["phi_deg"] = w
        fit.model = fit.model.with_params(phi_deg=w)
    return fit


def finite_bounds(model: Model, free: Sequence[str]) -> dict[str, tuple[float, float]]:
    """Finite fit bounds for parameters whose hard bounds are infinite.

    Angles (``*_deg``) get ±720°, others ±1e9 in their unit: wide enough never
    to bind, finite so the trust-region start is well defined.
    """
    specs = model.parameter_specs()
    out = {}
    for name in free:
        lo, hi = specs[name].bounds
        if math.isinf(lo) or math.isinf(hi):
            w = 720.0 if name.endswith("_deg") else 1e9
            out[name] = (max(lo, -w), min(hi, w))
    return out


def predict(model: Model, run: Run) -> np.ndarray:
    """Model reading at the run's samples given its reference torque."""
    return model.forward(run.kin, run.reference_nm)


def whiteness(residual: np.ndarray, step: int = 1, lags: int = 20) -> dict[str, float]:
    """Ljung–Box test of a residual decimated by ``step``.

    Returns
    -------
    dict
        ``q``, ``lags``, ``p_value``, ``step``, ``n`` and ``white`` (p > 0.01).
    """
    x = np.asarray(residual, float)[:: max(int(step), 1)]
    x = x[np.isfinite(x)]
    n = x.size
    h = int(min(lags, max(n // 10, 1)))
    if n < 20:
        return {"q": float("nan"), "lags": h, "p_value": float("nan"), "step": int(step),
                "n": n, "white": True}
    x = x - x.mean()
    denom = float(np.dot(x, x))
    rho = np.array([np.dot(x[:-k], x[k:]) / denom for k in range(1, h + 1)])
    q = float(n * (n + 2) * np.sum(rho ** 2 / (n - np.arange(1, h + 1))))
    p = float(chdtrc(h, q))  # χ²(h) survival function
    return {"q": q, "lags": h, "p_value": p, "step": int(step), "n": n, "white": bool(p > 0.01)}


def angle_bins(alpha_deg: np.ndarray, width_deg: float = 15.0) -> np.ndarray:
    """Bin edges, ``width_deg`` wide, covering the run's angles (whole multiples)."""
    lo = math.floor(float(np.min(alpha_deg)) / width_deg) * width_deg
    hi = math.ceil(float(np.max(alpha_deg)) / width_deg) * width_deg
    if hi <= lo:
        hi = lo + width_deg
    return np.arange(lo, hi + 0.5 * width_deg, width_deg)


def failure_table(run: Run, residual_nm: np.ndarray, noise: NoiseFloor,
                  width_deg: float = 15.0):
    """Residual per direction × speed × torque level × angle bin.

    Returns
    -------
    pandas.DataFrame
        ``direction, speed_dps, torque_level_nm, angle_lo_deg, angle_hi_deg, n,
        mean_nm, rms_nm, se_nm, z`` (z = mean / se), rest samples excluded.
    """
    import pandas as pd

    a = run.alpha_deg
    edges = angle_bins(a, width_deg)
    b = np.clip(np.digitize(a, edges) - 1, 0, edges.size - 2)
    df = pd.DataFrame({"direction": run.direction, "speed_dps": run.speed_dps,
                       "torque_level_nm": run.torque_level_nm, "bin": b,
                       "r": residual_nm, "r2": residual_nm ** 2})
    df = df[df["direction"] != "rest"]
    g = df.groupby(["direction", "speed_dps", "torque_level_nm", "bin"], sort=True)
    t = g.agg(n=("r", "size"), mean_nm=("r", "mean"), ms=("r2", "mean")).reset_index()
    t["rms_nm"] = np.sqrt(t["ms"])
    t["angle_lo_deg"] = edges[t["bin"].to_numpy()]
    t["angle_hi_deg"] = edges[t["bin"].to_numpy() + 1]
    t["se_nm"] = noise.sd_nm / np.sqrt(np.maximum(t["n"] / max(noise.tau, 1.0), 1.0))
    t["z"] = t["mean_nm"] / np.where(t["se_nm"] > 0, t["se_nm"], np.inf)
    t.loc[t["direction"] == "iso", "speed_dps"] = 0.0
    return t[["direction", "speed_dps", "torque_level_nm", "angle_lo_deg", "angle_hi_deg", "n",
              "mean_nm", "rms_nm", "se_nm", "z"]]


def region_words(row) -> str:
    """'eccentric at 300 °/s, 60 N·m, 60–80°: model reads 1.9 N·m low'."""
    d = DIRECTION_WORDS.get(str(row["direction"]), str(row["direction"]))
    parts = [d]
    if row["direction"] not in ("iso", "rest") and row["speed_dps"] > 0:
        parts.append(f"at {row['speed_dps']:g} °/s")
    where = " ".join(parts)
    if row["torque_level_nm"] > 0:
        where += f", {row['torque_level_nm']:g} N·m"
    m = float(row["mean_nm"])
    return (f"{where}, {row['angle_lo_deg']:.0f}…{row['angle_hi_deg']:.0f}°: model reads "
            f"{abs(m):.2g} N·m {'low' if m < 0 else 'high'}")


def worst_regions(table, noise: NoiseFloor, k: int = 5) -> list[str]:
    """The ``k`` worst cells in words (|z| > 3 and |mean| > noise/2), worst first."""
    t = table[(table["z"].abs() > 3.0) & (table["mean_nm"].abs() > 0.5 * noise.sd_nm)
              & (table["n"] >= 5)]
    t = t.reindex(t["mean_nm"].abs().sort_values(ascending=False).index)
    return [region_words(r) for _, r in t.head(k).iterrows()]


@dataclass
class Comparison:
    """Outcome of :func:`compare_model`."""

    model: Model
    fit: Any
    noise: NoiseFloor
    residual_nm: np.ndarray
    predicted_nm: np.ndarray
    table: Any
    worst: list[str]
    whiteness: dict[str, float]
    notes: list[str] = field(default_factory=list)
    signature: Any = None
    #: Fixed parameters whose value is a guess (e.g. the strap's fastening angle).
    guessed: list[str] = field(default_factory=list)

    @property
    def rms_nm(self) -> float:
        return float(self.fit.rms_nm)

    @property
    def ratio(self) -> float:
        """Residual RMS / noise floor."""
        return self.rms_nm / self.noise.sd_nm if self.noise.sd_nm > 0 else float("inf")

    @property
    def reaches_floor(self) -> bool:
        return at_noise_floor(self.rms_nm, self.noise.sd_nm)

    def params(self, plausibility: bool = True) -> dict[str, dict[str, Any]]:
        """Fitted parameters with 95 % bounds and plausibility."""
        return fit_params(self.fit)

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model.spec,
            "rms_nm": self.rms_nm,
            "noise_floor_nm": self.noise.sd_nm,
            "rms_over_noise": self.ratio,
            "reaches_noise_floor": self.reaches_floor,
            "n": int(self.fit.n), "n_eff": float(self.fit.n_eff),
            "bic": float(self.fit.bic),
            "params": fit_params(self.fit),
            "fixed": {k: v for k, v in self.model.describe()["params"].items()
                      if k not in self.fit.free},
            "noise": self.noise.to_dict(),
            "worst_regions": list(self.worst),
            "whiteness": self.whiteness,
            "signature": None if self.signature is None else self.signature.to_dict(),
            "guessed": list(self.guessed),
            "notes": list(self.notes),
        }


def fit_params(fit) -> dict[str, dict[str, Any]]:
    """Value, SE, 95 % interval, unit and plausibility of each fitted parameter.

    A parameter is plausible when its 95 % interval overlaps the
    ``Parameter.plausible`` range: −2 ± 15 N·s/m of damping is consistent with
    none, −260 ± 90 N/m of stiffness is not. The interval is cut at the
    parameter's hard bounds (a limb fitted to 0 kg gets [0, 0.23], not
    [−0.23, 0.23]): no value beyond them is possible. A parameter the run does
    not determine (``FitResult.undetermined``: a degenerate covariance) has no
    interval: SE and bounds NaN, ``determined`` false.
    """
    specs = fit.model.parameter_specs()
    loose = set(getattr(fit, "undetermined", ()))
    out = {}
    for i, name in enumerate(fit.free):
        v = fit.values[name]
        spec = specs[name]
        # plausibility from the Gauss–Newton covariance as fitted (a degenerate one included)
        half = Z95 * math.sqrt(max(float(fit.covariance[i, i]), 0.0))
        lo, hi = max(v - half, spec.bounds[0]), min(v + half, spec.bounds[1])
        plo, phi = spec.plausible
        ok = bool(spec.is_plausible(v) or (hi >= plo and lo <= phi))
        if name in loose:
            lo = hi = float("nan")
        out[name] = {"value": v, "stderr": fit.stderr[name], "ci95": [lo, hi],
                     "unit": spec.unit, "plausible_range": list(spec.plausible),
                     "plausible": ok, "determined": name not in loose}
    return out


def interval_text(p: dict[str, Any], digits: int = 4) -> str:
    """``[lo, hi]`` of one :func:`fit_params` entry, or ``undetermined`` (no interval)."""
    if not p.get("determined", True):
        return "undetermined"
    return f"[{p['ci95'][0]:.{digits}g}, {p['ci95'][1]:.{digits}g}]"


def run_noise(run: Run, residual_nm: np.ndarray) -> NoiseFloor:
    """Noise floor of ``run`` from the residual (see :mod:`.noise`)."""
    return estimate_noise_floor(residual_nm, run.kin.alpha_rad,
                                alpha_dot_rad_s=run.kin.alpha_dot_rad_s, time_s=run.kin.time_s,
                                condition=run.condition, rep=run.rep)


def compare_model(run: Run, model: Model, *, fixed: Sequence[str] = (),
                  extra_free: Sequence[str] = (), noise: NoiseFloor | None = None,
                  bin_deg: float = 15.0, signature: bool = True, fit=None,
                  previous: dict[str, float] | None = None,
                  thorough: bool = False) -> Comparison:
    """Fit ``model`` to ``run`` and describe the residual.

    Parameters
    ----------
    run : Run
        With a reference torque.
    model : Model
        Effects and fixed parameter values.
    fixed : sequence of str
        Parameters the user set (kept fixed).
    extra_free : sequence of str
        More parameters to fit (``--free``).
    noise : NoiseFloor, optional
        Estimated from the run when not given.
    bin_deg : float
        Angle bin width of the failure table, deg.
    fit : FitResult, optional
        An existing fit of this model to this run (not refitted).
    previous : dict, optional
        Fitted values of another model on this run (one rung down the ladder):
        one more start for the fit (:func:`fit_starts`).
    thorough : bool
        Fit every start on every sample (:func:`isocorrect.fit.leastsq.fit_model`).

    Returns
    -------
    Comparison
    """
    model, notes, guessed = prepare_fixed(model, run, fixed)
    free = free_parameters(model, fixed, extra_free)
    if noise is None:
        raw = model.forward(run.kin, run.reference_nm) - run.reading_nm \
            if run.reference_nm is not None else run.reading_nm
        noise = run_noise(run, raw)
    n_eff = noise.n_eff(len(run))
    if fit is None:
        fit = fit_run(run, model, free, n_eff=n_eff, previous=previous, thorough=thorough)
    resid = fit.residuals_nm
    table = failure_table(run, resid, noise, bin_deg)
    worst = worst_regions(table, noise)
    white = whiteness(resid, step=noise.decorrelation_lag)
    notes = list(run.notes) + notes
    if noise.lower_bound:
        notes.append(note("diagnose.noise_floor_lower_bound",
                          f"noise floor {noise.note}: a lower bound if the export was filtered"
                          if noise.method == "diff" else f"noise floor {noise.note}",
                          value=noise.sd_nm))
    guessed = [g for g in guessed if g not in fit.free]
    if guessed and at_noise_floor(fit.rms_nm, noise.sd_nm):
        notes.append(note("diagnose.guessed_at_floor",
                          "the fit reaches the noise floor, but " + ", ".join(guessed)
                          + " was guessed: a wrong value is absorbed by the fitted parameters "
                          "without raising the error, so their values depend on the guess",
                          value=list(guessed)))
    sig = None
    if signature:
        sig = describe_residual(run, resid, noise, effects=fit.model.effects)
    return Comparison(model=fit.model, fit=fit, noise=noise, residual_nm=resid,
                      predicted_nm=resid + run.reading_nm, table=table, worst=worst,
                      whiteness=white, notes=notes, signature=sig, guessed=guessed)


def fit_limb_angle(run: Run, model: Model, fixed: Sequence[str] = ()) -> dict[str, Any]:
    """Fit E, φ to a limb-angle channel: minimise Σ (β(α) − β_measured)², β in degrees.

    Returns a dict with the fitted model, values, 95 % bounds and the RMS in degrees.
    """
    if run.limb_angle_rad is None:
        raise InputError("the run has neither a reference torque nor a limb angle",
                         path=run.source)
    free = [p for p in ("E", "phi_deg") if p not in fixed]
    if not all(n in model.parameter_specs() and any(n in e.free_parameters
                                                    for e in model.effects)
               for n in ("E", "phi_deg")):
        raise ParameterError("a limb-angle channel only informs the offset: use `model` offset")
    meas = run.limb_angle_rad

    def resid(m):
        d = m.geometry(run.kin.alpha_rad).beta_rad - meas
        return np.angle(np.exp(1j * d)) / DEG

    starts = [{"E": 0.05, "phi_deg": p} for p in (0.0, 90.0, 180.0, 270.0)]
    fit = wrap_phi(fit_model(model, run.kin, np.zeros(len(run)), None, free, starts=starts,
                             residual_fn=resid, bounds=finite_bounds(model, free)))
    return {"fit": fit, "model": fit.model, "params": fit_params(fit), "rms_deg": fit.rms_nm}


__all__ = ["compare_model", "Comparison", "fit_run", "failure_table", "worst_regions",
           "whiteness", "free_parameters", "effect_free_parameters", "fit_params", "interval_text",
           "prepare_model", "prepare_fixed", "recorded_parameters", "fit_starts",
           "at_noise_floor", "run_noise", "fit_limb_angle", "REACH_FACTOR"]
