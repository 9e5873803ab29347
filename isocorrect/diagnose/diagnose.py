"""Which effect is the model missing? Rank candidate effects by evidence.

For every catalogue effect not in the model (and every plug-in given), the
augmented model is fitted and scored by

- ΔBIC = BIC(augmented) − BIC(model), with the Gaussian BIC of
  :func:`isocorrect.fit.leastsq.information_criteria` and the *same*
  effective sample size for every model, n_eff = n / τ, τ the noise's
  integrated autocorrelation time (:mod:`.noise`). Using the noise's τ and
  not each fit's own residual keeps a misfit (a strongly correlated
  residual) from buying a smaller penalty. ΔBIC < −10 is strong evidence.
- the cross-validated RMS on held-out repetitions: folds are whole
  repetitions (rep i → fold i mod k), never shuffled samples, so a model
  that only memorises one repetition's noise gains nothing. Refitted per
  fold where it decides; one Gauss–Newton step per fold for a candidate
  that cannot be accepted anyway (:mod:`.crossval`).
- plausibility: every fitted parameter inside its ``Parameter.plausible``
  range (a negative stiffness, friction above 1.5 or a 40 kg limb are not).

Candidates are ranked plausible first, then by ΔBIC; an effect with several
forms (``Effect.variants``: gravity as perfect weighing, one-angle weighing
with the angle free, the file's table) is tried in each and its best form
counts; forms that end at the same fit are listed once (:func:`merge_same`).
A candidate is *strong* when it is plausible, ΔBIC < −10 and it lowers the
cross-validated error. The ladder adds the strongest candidate
and searches again while one is strong (``steps`` times at most), also after
the error has reached the noise floor. It stops, and the JSON says why
(``stop``), when

- ``explained``: no candidate is strong, the residual is at the noise floor
  (RMS ≤ 1.1 × floor) *and* white (Ljung–Box on the residual decimated to the
  effective number of independent samples, n / τ, p > ``WHITE_P``); the floor of
  a model that takes α̈ from a noisy velocity holds the noise α̈ carries too
  (:func:`with_input_noise`);
- ``tie``: two effects are strong and their ΔBIC differ by less than
  ``TIE_DELTA_BIC``: the run cannot tell them apart, and the diagnosis names
  the runs that would (``Effect.identified_by``);
- ``outside``: no candidate is strong but the residual is above the floor or
  not white: something outside the catalogue is missing, described by its
  signature (:mod:`.signatures`);
- ``steps``: the step limit was reached while evidence was still strong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from isocorrect.physics import effects as _fx
from isocorrect.diagnose.compare import (
    REACH_FACTOR,
    Comparison,
    at_noise_floor,
    compare_model,
    fit_params,
    fit_run,
    fit_starts,
    free_parameters,
    prepare_model,
    whiteness,
)
from isocorrect.diagnose.crossval import cross_validated_rms, linearised_cv_rms
from isocorrect.diagnose.floor import with_input_noise
from isocorrect.diagnose.run import Run
from isocorrect.diagnose.signatures import describe_residual
from isocorrect.diagnose.weighing import equivalent_weigh_angles
from isocorrect.errors import FitError, ParameterError
from isocorrect.physics.model import Model

#: ΔBIC below this is strong evidence for the added effect.
STRONG_DELTA_BIC = -10.0
#: Two strong candidates whose ΔBIC differ by less than this are tied.
TIE_DELTA_BIC = 10.0
#: A candidate whose own parameter correlates with one of the model's beyond this is
#: entangled with it: the run cannot separate the two, so it explains nothing.
ENTANGLED = 0.998
#: A residual RMS below this fraction of the noise floor needs no whiteness test.
WELL_BELOW_FLOOR = 0.5
#: The stopping rule's whiteness level: a residual is white when the Ljung–Box p-value
#: exceeds it. Stricter than compare's 0.01 display: decimating coloured noise to n / τ
#: leaves a little correlation, and the ladder tests many residuals; a missing effect
#: gives p far below it.
WHITE_P = 1e-3


@dataclass
class Candidate:
    """One augmented model, fitted and scored."""

    effect: str
    model: Model
    fit: Any
    delta_bic: float
    cv_rms_nm: float
    rms_nm: float
    params: dict[str, dict[str, Any]]
    plausible: bool
    reaches_floor: bool
    error: str = ""
    variant: str = ""
    #: (own parameter, model parameter, correlation) when entangled (``ENTANGLED``).
    entangled: tuple | None = None
    #: The start of the form's own free parameters (e.g. the weighing angle's), if any.
    form: dict[str, Any] = field(default_factory=dict)
    #: Starts of other forms of this effect that ended at the same fit (:func:`merge_same`).
    merged_forms: list[dict[str, Any]] = field(default_factory=list)

    @property
    def label(self) -> str:
        """``gravity (weigh)``: the effect and the form tried."""
        return f"{self.effect} ({self.variant})" if self.variant else self.effect

    def to_dict(self) -> dict[str, Any]:
        return {"effect": self.effect, "variant": self.variant, "model": self.model.spec,
                "delta_bic": self.delta_bic,
                "cv_rms_nm": self.cv_rms_nm, "rms_nm": self.rms_nm, "params": self.params,
                "plausible": self.plausible, "reaches_noise_floor": self.reaches_floor,
                "entangled": None if self.entangled is None else list(self.entangled),
                "form": dict(self.form), "merged_forms": [dict(f) for f in self.merged_forms],
                **({"error": self.error} if self.error else {})}


@dataclass
class Step:
    """One rung of the model ladder."""

    model: Model
    comparison: Comparison
    cv_rms_nm: float
    delta_bic: float  # against the first rung
    added: str | None = None
    variant: str = ""

    def row(self) -> dict[str, Any]:
        c = self.comparison
        return {"model": self.model.spec, "added": self.added, "variant": self.variant,
                "params": {k: v["value"] for k, v in fit_params(c.fit).items()},
                "rms_nm": c.rms_nm, "noise_floor_nm": c.noise.sd_nm,
                "delta_bic": self.delta_bic, "cv_rms_nm": self.cv_rms_nm,
                "reaches_noise_floor": c.reaches_floor}


@dataclass
class Diagnosis:
    """Outcome of :func:`diagnose_run`."""

    base: Comparison
    base_cv_rms_nm: float
    candidates: list[Candidate]
    steps: list[Step]
    explained: bool
    explanation: list[str]
    words: list[str]
    final: Comparison
    noise_floor_nm: float
    notes: list[str] = field(default_factory=list)
    stop: dict[str, Any] = field(default_factory=dict)
    #: A one-angle gravity weighing in the final model: every angle in the run's range that
    #: fits equally well (:mod:`.weighing`); None otherwise.
    weigh_angles_deg: list[float] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.base.model.spec,
            "rms_nm": self.base.rms_nm,
            "cv_rms_nm": self.base_cv_rms_nm,
            "noise_floor_nm": self.noise_floor_nm,
            "reach_factor": REACH_FACTOR,
            "explained": self.explained,
            "explanation": self.explanation,
            "stop": self.stop,
            "final_model": self.final.model.spec,
            "final_rms_nm": self.final.rms_nm,
            "candidates": [c.to_dict() for c in self.candidates],
            "ladder": [s.row() for s in self.steps],
            "remaining": (None if self.final.signature is None
                          else self.final.signature.to_dict()),
            "worst_regions": self.final.worst,
            "summary": self.words,
            "base": self.base.to_dict(),
            "notes": self.notes,
            "weigh_angles_deg": self.weigh_angles_deg,
        }


def candidate_effects(model: Model, plugins: Sequence = ()) -> list:
    """Catalogue effects not in ``model``, then plug-ins not in it (instances)."""
    out = [cls() for name, cls in _fx.CATALOGUE.items() if name not in model.names]
    for p in plugins:
        if p.name not in model.names and all(p.name != o.name for o in out):
            out.append(p)
    return out


def candidate_forms(model: Model, run: Run, plugins: Sequence = (),
                    extra_params: dict[str, Any] | None = None) -> list[tuple]:
    """Every (effect, label, params, extra_free) a diagnosis tries on ``run``.

    Each candidate effect (:func:`candidate_effects`) in each of its
    ``variants``; an effect whose form the user fixed (a value in
    ``extra_params`` for one of the variant's parameters) is tried as given.
    """
    given = dict(extra_params or {})
    out = []
    for e in candidate_effects(model, plugins):
        forms = e.variants(run)
        if any(k in given for _, params, _ in forms for k in params):
            forms = [("", {}, ())]
        for label, params, free in forms:
            out.append((e, label, dict(params), tuple(free)))
    return out


def _augment(model: Model, effect, extra_params: dict[str, Any]) -> Model:
    names = {p.name for p in (*effect.parameters, *effect.options)}
    mine = {k: v for k, v in extra_params.items() if k in names}
    return model.with_effect(effect, **mine)


def score_candidate(run: Run, current: Comparison, current_model: Model, effect, *,
                    fixed: Sequence[str], extra_free: Sequence[str], extra_params: dict,
                    folds: np.ndarray, variant: tuple = ("", {}, ()),
                    cross_validate: bool = True, one_start: bool = False,
                    thorough: bool = False) -> Candidate:
    """Fit ``current_model`` + ``effect`` (in form ``variant``) and score it against ``current``.

    The cross-validated RMS of a candidate it can decide (plausible, strong,
    not entangled: :func:`accepted`) comes from refits of every fold
    (:func:`cross_validated_rms`); any other's, shown only, from one
    Gauss–Newton step per fold (:func:`linearised_cv_rms`), or NaN with
    ``cross_validate=False``. ``one_start``: start only from the current fit
    (a model already at the noise floor, checked for anything further).
    ``thorough``: every start fitted on every sample and every candidate
    cross-validated by refits (the reference the default is checked against).
    """
    label, vparams, vfree = variant
    n_eff = current.noise.n_eff(len(run))
    try:
        aug = _augment(current_model, effect, {**extra_params, **vparams})
        aug, _ = prepare_model(aug, run, [*fixed, *vparams])  # the form tried stays as tried
        free = free_parameters(aug, fixed, [*extra_free, *vfree])
        # the current fit is one start; the base fit's geometry may have absorbed part of
        # the missing effect, so the effects' own starts are others (compare.fit_starts)
        starts = fit_starts(run, aug, free, dict(current.fit.values))[:1] if one_start else None
        fit = fit_run(run, aug, free, n_eff=n_eff, previous=dict(current.fit.values),
                      starts=starts, warm_up=one_start, thorough=thorough)
        params = fit_params(fit)
        plausible = all(v["plausible"] for v in params.values())
        delta = float(fit.bic - current.fit.bic)
        tangle = entanglement(fit, current.fit.free)
        if (thorough and cross_validate) or (plausible and delta < STRONG_DELTA_BIC
                                           and tangle is None):
            cv = cross_validated_rms(run, aug, free, dict(fit.values), folds, thorough=thorough)
        else:
            cv = linearised_cv_rms(fit, folds) if cross_validate else float("nan")
    except (FitError, ParameterError) as exc:
        return Candidate(effect=effect.name, model=current_model, fit=None,
                         delta_bic=float("inf"), cv_rms_nm=float("nan"), rms_nm=float("nan"),
                         params={}, plausible=False, reaches_floor=False, error=str(exc),
                         variant=label)
    return Candidate(effect=effect.name, model=fit.model, fit=fit, delta_bic=delta,
                     cv_rms_nm=cv, rms_nm=fit.rms_nm, params=params, plausible=plausible,
                     reaches_floor=at_noise_floor(fit.rms_nm, current.noise.sd_nm),
                     variant=label, entangled=tangle, form={k: v for k, v in vparams.items()
                                                            if k in vfree})


def entanglement(fit, model_free: Sequence[str]) -> tuple | None:
    """The strongest correlation of a candidate's own parameters with the model's, when it
    exceeds ``ENTANGLED``: ``(own, model's, r)``; else None."""
    free = list(fit.free)
    worst = None
    for i, a in enumerate(free):
        if a in model_free:
            continue
        for j, b in enumerate(free):
            r = float(fit.correlation[i, j])
            if b in model_free and abs(r) > ENTANGLED and (worst is None or abs(r) > abs(worst[2])):
                worst = (a, b, r)
    return worst


#: Two forms of one effect end at the same fit when their residuals differ by less than
#: this fraction of the noise floor (RMS of the difference).
SAME_FIT = 1e-3


def merge_same(cands: Sequence[Candidate], noise_sd_nm: float) -> list[Candidate]:
    """The candidates with forms of one effect that ended at the same fit listed once.

    Two forms (e.g. one-angle gravity weighing started either side of vertical)
    are the same fit when their residuals differ by less than ``SAME_FIT`` ×
    the noise floor; the better one (lower ΔBIC) stays, and records the other's
    start in ``merged_forms``. Order kept.
    """
    out: list[Candidate] = []
    for c in cands:
        twin = next((i for i, o in enumerate(out) if _same_fit(o, c, noise_sd_nm)), None)
        if twin is None:
            out.append(c)
            continue
        keep, drop = (out[twin], c) if out[twin].delta_bic <= c.delta_bic else (c, out[twin])
        keep.merged_forms = [*keep.merged_forms, drop.form, *drop.merged_forms]
        out[twin] = keep
    return out


def _same_fit(a: Candidate, b: Candidate, noise_sd_nm: float) -> bool:
    if a.fit is None or b.fit is None or a.effect != b.effect or a.variant != b.variant:
        return False
    d = np.asarray(a.fit.residuals_nm) - np.asarray(b.fit.residuals_nm)
    return bool(math.sqrt(float(np.mean(d * d))) < SAME_FIT * noise_sd_nm)


def merged_words(cands: Sequence[Candidate]) -> list[str]:
    """One line per candidate whose forms merged: which starts ended at the same fit."""
    out = []
    for c in cands:
        if not c.merged_forms or not c.form:
            continue
        starts = [c.form, *c.merged_forms]
        names = list(c.form)
        shown = " and ".join(", ".join(f"{k} = {_fmt(f.get(k))}" for k in names) for f in starts)
        out.append(f"{c.label}: the starts {shown} end at the same fit (listed once)")
    return out


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def rank(cands: list[Candidate]) -> list[Candidate]:
    """Plausible first, then by ΔBIC (failed fits last)."""
    return sorted(cands, key=lambda c: (c.fit is None, not c.plausible, c.delta_bic))


def accepted(c: Candidate, current_cv: float) -> bool:
    """Whether a candidate is strong: plausible, ΔBIC < −10, lower cross-validated error."""
    if c.fit is None or not c.plausible or not (c.delta_bic < STRONG_DELTA_BIC):
        return False
    if c.entangled is not None:
        return False
    if math.isfinite(c.cv_rms_nm) and math.isfinite(current_cv):
        return c.cv_rms_nm < current_cv
    return True


def strong_candidates(ranked: Sequence[Candidate], current_cv: float) -> list[Candidate]:
    """The strong candidates (:func:`accepted`), the best form of each effect, best first."""
    out: dict[str, Candidate] = {}
    for c in ranked:
        if accepted(c, current_cv) and c.effect not in out:
            out[c.effect] = c
    return sorted(out.values(), key=lambda c: c.delta_bic)


def residual_test(comp: Comparison) -> dict[str, Any]:
    """The stopping rule's test of a residual: at the noise floor, and white.

    Whiteness: Ljung–Box on the residual decimated to the effective number of
    independent samples (every ⌈τ⌉-th sample, at least the noise's
    decorrelation lag); a residual well below the floor (RMS <
    ``WELL_BELOW_FLOOR`` × floor) passes without it.
    """
    nf = comp.noise
    step = max(int(nf.decorrelation_lag), int(math.ceil(nf.tau)))
    w = whiteness(comp.residual_nm, step=step)
    below = comp.rms_nm < WELL_BELOW_FLOOR * nf.sd_nm
    white = bool(w["p_value"] > WHITE_P) if math.isfinite(w["p_value"]) else True
    return {"at_noise_floor": bool(comp.reaches_floor), "rms_over_noise": comp.ratio,
            "noise_floor_nm": nf.sd_nm, "noise_floor_note": nf.note,
            "white": bool(white or below), "white_p_level": WHITE_P, "whiteness": w,
            "n_eff": nf.n_eff(comp.residual_nm.size)}


def _ladder(run, base, base_cv, noise, fold_ids, *, fixed, extra_free, extra_params, plugins,
            steps, bin_deg, thorough=False):
    """Add the strongest candidate while one is strong; return the ladder and why it stopped."""
    ladder = [Step(base.model, base, base_cv, 0.0)]
    first_ranked: list[Candidate] = []
    explanation: list[str] = []
    current, current_cv = base, base_cv
    tie: list[Candidate] = []
    reason = "steps"
    for step in range(max(int(steps), 0) + 1):
        forms = candidate_forms(current.model, run, plugins, extra_params)
        ranked = rank(merge_same([
            score_candidate(run, current, current.model, e, fixed=fixed, extra_free=extra_free,
                            extra_params=extra_params, folds=fold_ids,
                            variant=(label, params, free), cross_validate=step == 0,
                            one_start=step > 0 and current.reaches_floor, thorough=thorough)
            for e, label, params, free in forms], noise.sd_nm))
        if step == 0:
            first_ranked = ranked
        strong = strong_candidates(ranked, current_cv)
        if not strong:
            reason = "none_strong"
            break
        best = strong[0]
        tie = [best, *(c for c in strong[1:] if c.delta_bic - best.delta_bic < TIE_DELTA_BIC)]
        if len(tie) > 1:
            reason = "tie"
            break
        tie = []
        if step == max(int(steps), 0):
            break  # evidence still strong, but no more steps
        comp = compare_model(run, best.model, fixed=fixed, extra_free=extra_free, noise=noise,
                             bin_deg=bin_deg, fit=best.fit)
        explanation.append(best.effect)
        ladder.append(Step(best.model, comp, best.cv_rms_nm, float(comp.fit.bic - base.fit.bic),
                           added=best.effect, variant=best.variant))
        current, current_cv = comp, best.cv_rms_nm
    return ladder, first_ranked, explanation, current, reason, tie


def stop_record(reason: str, test: dict[str, Any], tie: Sequence[Candidate], steps: int,
                plugins: Sequence = ()) -> dict[str, Any]:
    """Why the ladder stopped, for the JSON (see the module docstring)."""
    if reason == "none_strong":
        reason = "explained" if test["at_noise_floor"] and test["white"] else "outside"
    rec: dict[str, Any] = {"reason": reason, "steps_limit": int(steps),
                           "strong_delta_bic": STRONG_DELTA_BIC, "tie_delta_bic": TIE_DELTA_BIC,
                           **test, "tie": None}
    if tie:
        by_name = {**{n: c for n, c in _fx.CATALOGUE.items()}, **{p.name: p for p in plugins}}
        rec["tie"] = [{"effect": c.effect, "variant": c.variant, "delta_bic": c.delta_bic,
                       "identified_by": getattr(by_name.get(c.effect), "identified_by", "")}
                      for c in tie]
    return rec


def _identified_by(name: str) -> str:
    cls = _fx.CATALOGUE.get(name)
    return getattr(cls, "identified_by", "") or "a run that varies what the effect depends on"


def diagnose_run(run: Run, model: Model, *, fixed: Sequence[str] = (),
                 extra_free: Sequence[str] = (), extra_params: dict[str, Any] | None = None,
                 plugins: Sequence = (), folds: int = 5, steps: int = 4,
                 bin_deg: float = 15.0, thorough: bool = False) -> Diagnosis:
    """Compare ``model`` with ``run`` and rank the effects that could be missing.

    Parameters
    ----------
    run : Run
        With a reference torque.
    model : Model
        The starting model (user-set parameters in ``fixed`` stay fixed).
    extra_params : dict, optional
        Values for parameters of candidate effects (e.g. ``gravity_model``).
    plugins : sequence of Effect
        User effects, tried as candidates too.
    folds : int
        Cross-validation folds (whole repetitions).
    steps : int
        Largest number of effects added one after the other.
    thorough : bool
        Fit every start of every fit on every sample and cross-validate every
        first-rank candidate by refits (:func:`score_candidate`): the same
        conclusions, several times slower; the reference the default is tested against.

    Returns
    -------
    Diagnosis
        ``stop`` says why the ladder stopped (module docstring).
    """
    extra_params = dict(extra_params or {})
    fold_ids = run.folds(folds)
    base = compare_model(run, model, fixed=fixed, extra_free=extra_free, bin_deg=bin_deg,
                         thorough=thorough)
    noise = base.noise
    base_free = free_parameters(base.model, fixed, extra_free)
    base_cv = cross_validated_rms(run, base.model, base_free, dict(base.fit.values), fold_ids,
                                  thorough=thorough)
    ladder, ranked, added, final, reason, tie = _ladder(
        run, base, base_cv, noise, fold_ids, fixed=fixed, extra_free=extra_free,
        extra_params=extra_params, plugins=plugins, steps=steps, bin_deg=bin_deg,
        thorough=thorough)
    final, input_words = with_input_noise(run, final)
    stop = stop_record(reason, residual_test(final), tie, steps, plugins)
    if stop["at_noise_floor"] and not stop["white"]:  # small, but structured: describe it
        final.signature = describe_residual(run, final.residual_nm, noise,
                                            effects=final.model.effects, structured=True)
    explained = stop["reason"] == "explained"
    words = _summary(base, final, ranked, added, stop, noise.sd_nm)
    words[1 + len(added):1 + len(added)] = input_words
    words += merged_words(ranked)
    weigh = _weigh_angles(run, final.model)
    if weigh is not None:
        words.append(_weigh_words(weigh, final.model.params["weigh_angle_deg"]))
    return Diagnosis(base=base, base_cv_rms_nm=base_cv, candidates=ranked, steps=ladder,
                     explained=explained, explanation=added if explained else [],
                     words=words, final=final, noise_floor_nm=noise.sd_nm,
                     notes=list(base.notes), stop=stop, weigh_angles_deg=weigh)


def _weigh_angles(run: Run, model: Model) -> list[float] | None:
    """The weighing angles in the run's range equivalent to the fitted one (weigh form)."""
    p = model.params
    if "gravity" not in model.names or p.get("gravity_model") != "weigh":
        return None
    return equivalent_weigh_angles(p, float(np.min(run.alpha_deg)), float(np.max(run.alpha_deg)))


def _weigh_words(angles: Sequence[float], fitted_deg: float) -> str:
    if len(angles) == 1:
        return (f"gravity weighed at one angle: {angles[0]:.1f}°, the only angle in the run's "
                f"range with the fitted weighing scale (fitted as {fitted_deg:.1f}°)")
    listed = ", ".join(f"{a:.1f}°" for a in angles) or "none in the run's range"
    return (f"gravity weighed at one angle: the run fixes only the weighing's scale, which "
            f"these angles share: {listed} (fitted as {fitted_deg:.1f}°); the ergometer's "
            "record of where it weighed the limb tells them apart")


def _summary(base, final, ranked, added, stop, floor) -> list[str]:
    explained = stop["reason"] == "explained"
    w = [f"{base.model.spec}: residual RMS {base.rms_nm:.3g} N·m, noise floor {floor:.3g} N·m "
         f"({base.rms_nm / floor:.2f}×)"]
    if explained and not added:
        w.append("the model already reaches the noise floor with a white residual: no effect "
                 "is missing")
        return w
    for eff in added:
        w.append(f"adding {eff}" if explained else f"adding {eff} lowers the error")
    if added:
        w.append(f"{final.model.spec}: residual RMS {final.rms_nm:.3g} N·m "
                 f"({final.ratio:.2f}× the noise floor)")
    if explained:
        w.append(f"explained: {' + '.join(added)} brings the error to the noise floor, the "
                 "residual is white and no further effect has strong evidence")
        return w
    w.extend(_not_explained_words(stop, ranked, final))
    return w


def _not_explained_words(stop, ranked, final) -> list[str]:
    reason = stop["reason"]
    if reason == "tie":
        a, b = stop["tie"][0], stop["tie"][1]
        return [f"not separable: {a['effect']} (ΔBIC {a['delta_bic']:.0f}) and {b['effect']} "
                f"(ΔBIC {b['delta_bic']:.0f}) fit this run equally well (within "
                f"{TIE_DELTA_BIC:g}); to tell them apart record {a['identified_by']} "
                f"({a['effect']}) and {b['identified_by']} ({b['effect']})"]
    if reason == "steps":
        return [f"stopped after {stop['steps_limit']} added effects while evidence was still "
                "strong: allow more steps"]
    w = []
    if stop["at_noise_floor"] and not stop["white"]:
        w.append(f"the error is at the noise floor (RMS ≤ {REACH_FACTOR:g}× the floor) but the "
                 f"residual is not white (Ljung–Box p = {stop['whiteness']['p_value']:.2g}): "
                 "structure is left")
    for c in [c for c in ranked if c.entangled is not None
              and c.delta_bic < STRONG_DELTA_BIC][:2]:
        own, other, r = c.entangled
        w.append(f"{c.label} would fit better (ΔBIC {c.delta_bic:.0f}) but only by trading {own} "
                 f"against {other} (correlation {r:+.3f}): this run cannot separate them; "
                 f"record {_identified_by(c.effect)}")
    implausible = [c for c in ranked if c.fit is not None and not c.plausible
                   and c.delta_bic < STRONG_DELTA_BIC]
    for c in implausible[:3]:
        bad = [k for k, v in c.params.items() if not v["plausible"]]
        w.append(f"{c.label} would fit better (ΔBIC {c.delta_bic:.0f}) but only with "
                 + ", ".join(f"{k} = {c.params[k]['value']:.3g} {c.params[k]['unit']}"
                             for k in bad) + ", which is not physically plausible")
    w.append("no catalogue effect explains what is left: something outside the catalogue "
             "is missing")
    if final.signature is not None:
        w.extend(f"what remains: {x}" for x in final.signature.words)
    return w


__all__ = ["diagnose_run", "Diagnosis", "Candidate", "Step", "cross_validated_rms",
           "linearised_cv_rms", "merge_same",
           "candidate_effects", "candidate_forms", "strong_candidates", "residual_test",
           "STRONG_DELTA_BIC", "TIE_DELTA_BIC"]
