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
  that only memorises one repetition's noise gains nothing.
- plausibility: every fitted parameter inside its ``Parameter.plausible``
  range (a negative stiffness, friction above 1.5 or a 40 kg limb are not).

Candidates are ranked plausible first, then by ΔBIC. The best one is taken
as the explanation only if it is plausible, ΔBIC < −10 and it lowers the
cross-validated error; the search then repeats from the augmented model
(``steps`` times at most) until the error reaches the noise floor
(RMS ≤ 1.1 × noise floor: ``explained``). When no catalogue effect gets
there, the diagnosis says so ("something outside the catalogue is missing")
and describes what remains by its signature (:mod:`.signatures`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from isocorrect import effects as _fx
from isocorrect.diagnose.compare import (REACH_FACTOR, Comparison, at_noise_floor,
                                         compare_model, fit_params, fit_run,
                                         free_parameters, prepare_model)
from isocorrect.diagnose.run import Run
from isocorrect.errors import FitError, ParameterError
from isocorrect.model import Model

#: ΔBIC below this is strong evidence for the added effect.
STRONG_DELTA_BIC = -10.0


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

    def to_dict(self) -> dict[str, Any]:
        return {"effect": self.effect, "model": self.model.spec, "delta_bic": self.delta_bic,
                "cv_rms_nm": self.cv_rms_nm, "rms_nm": self.rms_nm, "params": self.params,
                "plausible": self.plausible, "reaches_noise_floor": self.reaches_floor,
                **({"error": self.error} if self.error else {})}


@dataclass
class Step:
    """One rung of the model ladder."""

    model: Model
    comparison: Comparison
    cv_rms_nm: float
    delta_bic: float  # against the first rung
    added: str | None = None

    def row(self) -> dict[str, Any]:
        c = self.comparison
        return {"model": self.model.spec, "added": self.added,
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

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.base.model.spec,
            "rms_nm": self.base.rms_nm,
            "cv_rms_nm": self.base_cv_rms_nm,
            "noise_floor_nm": self.noise_floor_nm,
            "reach_factor": REACH_FACTOR,
            "explained": self.explained,
            "explanation": self.explanation,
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
        }


def cross_validated_rms(run: Run, model: Model, free: Sequence[str], start: dict[str, float],
                        folds: np.ndarray) -> float:
    """RMS of held-out residuals, each fold fitted on the others (blocked by repetition).

    Returns NaN when the run has fewer than two folds.
    """
    ids = np.unique(folds[folds >= 0])
    if ids.size < 2:
        return float("nan")
    sq = 0.0
    count = 0
    for f in ids:
        test = folds == f
        train = ~test
        sub = run.subset(train)
        try:
            fit = fit_run(sub, model, free, n_eff=float(np.count_nonzero(train)),
                          starts=[start]) if free else None
        except FitError:
            return float("nan")
        m = fit.model if fit is not None else model
        held = run.subset(test)
        e = m.forward(held.kin, held.reference_nm) - held.reading_nm
        sq += float(np.dot(e, e))
        count += e.size
    return math.sqrt(sq / max(count, 1))


def candidate_effects(model: Model, plugins: Sequence = ()) -> list:
    """Catalogue effects not in ``model``, then plug-ins not in it (instances)."""
    out = [cls() for name, cls in _fx.CATALOGUE.items() if name not in model.names]
    for p in plugins:
        if p.name not in model.names and all(p.name != o.name for o in out):
            out.append(p)
    return out


def _augment(model: Model, effect, extra_params: dict[str, Any]) -> Model:
    names = {p.name for p in (*effect.parameters, *effect.options)}
    mine = {k: v for k, v in extra_params.items() if k in names}
    return model.with_effect(effect, **mine)


def score_candidate(run: Run, current: Comparison, current_model: Model, effect, *,
                    fixed: Sequence[str], extra_free: Sequence[str], extra_params: dict,
                    folds: np.ndarray) -> Candidate:
    """Fit ``current_model`` + ``effect`` and score it against ``current``."""
    n_eff = current.noise.n_eff(len(run))
    try:
        aug = _augment(current_model, effect, extra_params)
        aug, _ = prepare_model(aug, run, fixed)
        free = free_parameters(aug, fixed, extra_free)
        # the current fit is one start; the base fit's geometry may have absorbed part of
        # the missing effect, so the linear offset estimate and φ a quarter turn away are
        # others (compare.fit_starts: the same starts as compare's ladder)
        fit = fit_run(run, aug, free, n_eff=n_eff, previous=dict(current.fit.values))
        cv = cross_validated_rms(run, aug, free, dict(fit.values), folds)
    except (FitError, ParameterError) as exc:
        return Candidate(effect=effect.name, model=current_model, fit=None,
                         delta_bic=float("inf"), cv_rms_nm=float("nan"), rms_nm=float("nan"),
                         params={}, plausible=False, reaches_floor=False, error=str(exc))
    params = fit_params(fit)
    plausible = all(v["plausible"] for v in params.values())
    return Candidate(effect=effect.name, model=fit.model, fit=fit,
                     delta_bic=float(fit.bic - current.fit.bic), cv_rms_nm=cv,
                     rms_nm=fit.rms_nm, params=params, plausible=plausible,
                     reaches_floor=at_noise_floor(fit.rms_nm, current.noise.sd_nm))


def rank(cands: list[Candidate]) -> list[Candidate]:
    """Plausible first, then by ΔBIC (failed fits last)."""
    return sorted(cands, key=lambda c: (c.fit is None, not c.plausible, c.delta_bic))


def accepted(c: Candidate, current_cv: float) -> bool:
    """Whether a candidate counts as (part of) the explanation."""
    if c.fit is None or not c.plausible or not (c.delta_bic < STRONG_DELTA_BIC):
        return False
    if math.isfinite(c.cv_rms_nm) and math.isfinite(current_cv):
        return c.cv_rms_nm < current_cv
    return True


def diagnose_run(run: Run, model: Model, *, fixed: Sequence[str] = (),
                 extra_free: Sequence[str] = (), extra_params: dict[str, Any] | None = None,
                 plugins: Sequence = (), folds: int = 5, steps: int = 2,
                 bin_deg: float = 15.0) -> Diagnosis:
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

    Returns
    -------
    Diagnosis
    """
    extra_params = dict(extra_params or {})
    fold_ids = run.folds(folds)
    base = compare_model(run, model, fixed=fixed, extra_free=extra_free, bin_deg=bin_deg)
    noise = base.noise
    base_free = free_parameters(base.model, fixed, extra_free)
    base_cv = cross_validated_rms(run, base.model, base_free, dict(base.fit.values), fold_ids)
    ladder = [Step(base.model, base, base_cv, 0.0)]
    first_ranked: list[Candidate] = []
    explanation: list[str] = []
    current, current_cv = base, base_cv
    for step in range(max(int(steps), 0)):
        if current.reaches_floor:
            break
        cands = [score_candidate(run, current, current.model, e, fixed=fixed,
                                 extra_free=extra_free, extra_params=extra_params,
                                 folds=fold_ids)
                 for e in candidate_effects(current.model, plugins)]
        ranked = rank(cands)
        if step == 0:
            first_ranked = ranked
        best = next((c for c in ranked if accepted(c, current_cv)), None)
        if best is None:
            break
        comp = compare_model(run, best.model, fixed=fixed, extra_free=extra_free, noise=noise,
                             bin_deg=bin_deg, fit=best.fit)
        explanation.append(best.effect)
        ladder.append(Step(best.model, comp, best.cv_rms_nm,
                           float(comp.fit.bic - base.fit.bic), added=best.effect))
        current, current_cv = comp, best.cv_rms_nm
    explained = current.reaches_floor
    words = _summary(base, current, first_ranked, explanation, explained, noise.sd_nm)
    return Diagnosis(base=base, base_cv_rms_nm=base_cv, candidates=first_ranked, steps=ladder,
                     explained=explained, explanation=explanation if explained else [],
                     words=words, final=current, noise_floor_nm=noise.sd_nm,
                     notes=list(base.notes))


def _summary(base, final, ranked, added, explained, floor) -> list[str]:
    w = [f"{base.model.spec}: residual RMS {base.rms_nm:.3g} N·m, noise floor {floor:.3g} N·m "
         f"({base.rms_nm / floor:.2f}×)"]
    if base.reaches_floor:
        w.append("the model already reaches the noise floor: no effect is missing")
        return w
    for eff in added:
        w.append(f"adding {eff}" if explained else
                 f"adding {eff} lowers the error, but not to the noise floor "
                 f"(RMS ≤ {REACH_FACTOR:g}× the floor)")
    if added:
        w.append(f"{final.model.spec}: residual RMS {final.rms_nm:.3g} N·m "
                 f"({final.rms_nm / floor:.2f}× the noise floor)")
    if explained:
        w.append(f"explained: {' + '.join(added)} brings the error to the noise floor")
        return w
    implausible = [c for c in ranked if c.fit is not None and not c.plausible
                   and c.delta_bic < STRONG_DELTA_BIC]
    for c in implausible[:3]:
        bad = [k for k, v in c.params.items() if not v["plausible"]]
        w.append(f"{c.effect} would fit better (ΔBIC {c.delta_bic:.0f}) but only with "
                 + ", ".join(f"{k} = {c.params[k]['value']:.3g} {c.params[k]['unit']}"
                             for k in bad) + ", which is not physically plausible")
    w.append("no catalogue effect brings the error near the noise floor: "
             "something outside the catalogue is missing")
    if final.signature is not None:
        w.extend(f"what remains: {x}" for x in final.signature.words)
    return w


__all__ = ["diagnose_run", "Diagnosis", "Candidate", "Step", "cross_validated_rms",
           "candidate_effects", "STRONG_DELTA_BIC"]
