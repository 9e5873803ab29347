"""Models from their written form, and a ladder of models compared with one run.

What ``isocorrect compare`` does in one call (:func:`run_compare`), for any caller:
each model fitted with the same noise floor and effective sample size, its
cross-validated error on held-out repetitions, and one row per model for the
ladder table (docs/plugins.md for user effects).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

from isocorrect.physics import effects as _fx
from isocorrect.diagnose.compare import Comparison, compare_model, free_parameters
from isocorrect.diagnose.diagnose import cross_validated_rms
from isocorrect.diagnose.run import Run
from isocorrect.errors import ParameterError
from isocorrect.physics.model import Model


def effect_parameter_names(effect) -> set[str]:
    """Names of an effect's parameters and options (class or instance)."""
    return {p.name for p in (*effect.parameters, *effect.options)}


def build_models(specs: Sequence[str], values: dict[str, Any],
                 plugins: Sequence = ()) -> list[tuple[Model, list[str]]]:
    """Models from specs like ``"offset+gravity"``, each with the values that apply to it.

    Parameters
    ----------
    specs : sequence of str
        One spec per model: effect names joined by ``+`` or ``,``.
    values : dict
        Parameter values the user set; each model takes those of its own effects.
    plugins : sequence of Effect
        User effects, named in specs like catalogue effects.

    Returns
    -------
    list of (Model, list of str)
        Each model and the names of the parameters set in it (kept fixed in a fit).

    Raises
    ------
    ParameterError
        An unknown effect (``param="model"``), an empty spec, or a value for a
        parameter no effect has (``param="set"``).
    """
    by_name = {p.name: p for p in plugins}
    models = []
    for spec in specs:
        items: list = []
        for part in spec.replace(",", "+").split("+"):
            part = part.strip()
            if not part:
                continue
            if part in by_name:
                items.append(by_name[part])
            elif part.lower() in _fx.CATALOGUE:
                items.append(part.lower())
            else:
                raise ParameterError(f"unknown effect {part!r}; choose from "
                                     f"{', '.join([*_fx.CATALOGUE, *by_name])}",
                                     param="model", value=spec)
        if not items:
            raise ParameterError("the model is empty: give e.g. offset", param="model",
                                 value=spec)
        probe = Model(items)
        names = set().union(*(effect_parameter_names(e) for e in probe.effects))
        mine = {k: v for k, v in values.items() if k in names}
        models.append((Model(items, **mine), sorted(mine)))
    known = set().union(*(effect_parameter_names(c) for c in
                          [*_fx.CATALOGUE.values(), *plugins]))
    unknown = [k for k in values if k not in known]
    if unknown:
        raise ParameterError(f"unknown parameter {unknown[0]!r} ('isocorrect effects' "
                             "lists them)", param="set", value=unknown[0])
    return models


@dataclass
class CompareResult:
    """A ladder of models compared with one run.

    Attributes
    ----------
    comparisons : list of Comparison
        One per model, in the order given.
    rows : list of dict
        One row per model for the ladder table (:mod:`.ladder`): model, params, RMS,
        noise floor, ΔBIC against the first model, cross-validated RMS, whether it
        reaches the noise floor.
    """

    comparisons: list[Comparison] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def last(self) -> Comparison:
        """The last (largest) model's comparison."""
        return self.comparisons[-1]


def run_compare(run: Run, models: Sequence[tuple[Model, Sequence[str]]], *,
                extra_free: Sequence[str] = (), bin_deg: float = 15.0,
                folds: int = 5) -> CompareResult:
    """Fit each model to ``run`` and compare them on one noise floor.

    Parameters
    ----------
    run : Run
        With a reference torque.
    models : sequence of (Model, fixed names)
        As :func:`build_models` returns them.
    extra_free : sequence of str
        More parameters to fit in every model.
    bin_deg : float
        Angle bin width of the failure table, deg.
    folds : int
        Cross-validation folds (whole repetitions).

    Returns
    -------
    CompareResult
    """
    out = CompareResult()
    noise = None
    fold_ids = run.folds(folds)
    for model, fixed in models:
        previous = dict(out.comparisons[-1].fit.values) if out.comparisons else None
        # the previous rung's fit is one more start (the same starts as diagnose)
        c = compare_model(run, model, fixed=fixed, extra_free=extra_free, noise=noise,
                          bin_deg=bin_deg, previous=previous)
        noise = c.noise  # one noise floor (and n_eff) for every model of the ladder
        cv = cross_validated_rms(run, c.model, free_parameters(c.model, fixed, extra_free),
                                 dict(c.fit.values), fold_ids)
        out.comparisons.append(c)
        out.rows.append({"model": c.model.spec, "added": None, "params": dict(c.fit.values),
                         "rms_nm": c.rms_nm, "noise_floor_nm": c.noise.sd_nm,
                         "delta_bic": float(c.fit.bic - out.comparisons[0].fit.bic),
                         "cv_rms_nm": cv, "reaches_noise_floor": c.reaches_floor})
    return out


__all__ = ["build_models", "run_compare", "CompareResult", "effect_parameter_names"]
