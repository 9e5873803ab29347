"""One self-contained HTML report (PNGs embedded) plus the PNG files.

``write_report(folder, run, stages, ...)`` writes, for each stage (a model
tried: before and after the added effect), ``NN_<model>_measured.png`` and
``NN_<model>_residual.png``, and ``report.html`` holding the same images
inline (base64), the ladder, the candidate ranking, the worst regions, the
whiteness test of each model, why the ladder stopped and any tie between
candidates (with the runs that would separate them), and the provenance
record. Every file is written atomically (docs/report.md).
"""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path
from typing import Any, Sequence

from isocorrect.diagnose.plots import measured_vs_model, png_bytes, residual_vs_angle, save_png
from isocorrect.errors import InputError
from isocorrect.io.atomic import output_set
from isocorrect.io.privacy import public_file_name
from isocorrect.io.write import atomic_write


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_+-]+", "_", text)[:60]


def _table(rows: Sequence[dict[str, Any]], cols: Sequence[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = []
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            if isinstance(v, float):
                v = f"{v:.4g}"
            elif isinstance(v, dict):
                v = ", ".join(f"{k}={x:.4g}" if isinstance(x, float) else f"{k}={x}"
                              for k, x in v.items())
            cells.append(f"<td>{html.escape(str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


#: Why the ladder stopped, in words (``Diagnosis.stop["reason"]``).
STOP_WORDS = {
    "explained": "the residual is at the noise floor and white, and no further candidate "
                 "has strong evidence with plausible parameters",
    "outside": "not explained: no candidate has strong evidence, but the residual is above "
               "the noise floor or not white; something outside the catalogue is missing",
    "tie": "not separable: two candidates fit this run equally well",
    "steps": "the step limit was reached while evidence was still strong",
}


def _yes(flag) -> str:
    return "pass" if flag else "FAIL"


def whiteness_rows(stages: Sequence[tuple[str, Any]], stop: dict[str, Any] | None
                   ) -> list[dict[str, Any]]:
    """One row per model of its Ljung–Box whiteness test, and the stopping rule's own.

    Parameters
    ----------
    stages : sequence of (label, Comparison)
    stop : dict or None
        ``Diagnosis.stop`` (its test is on the last model's residual).

    Returns
    -------
    list of dict
        ``model, test, Q, lags, p, samples tested, effective n, level, result``.
    """
    rows = []
    for label, comp in stages:
        w = comp.whiteness
        rows.append({"model": label, "test": "display (compare)", "Q": w["q"], "lags": w["lags"],
                     "p": w["p_value"], "samples tested": f"{w['n']} (one in {w['step']})",
                     "effective n": round(comp.noise.n_eff(len(comp.residual_nm))), "level": 0.01,
                     "result": _yes(w["white"])})
    if stop and stop.get("whiteness") and stages:
        w = stop["whiteness"]
        rows.append({"model": stages[-1][0], "test": "stopping rule", "Q": w["q"],
                     "lags": w["lags"], "p": w["p_value"],
                     "samples tested": f"{w['n']} (one in {w['step']})",
                     "effective n": round(stop["n_eff"]) if "n_eff" in stop else "",
                     "level": stop["white_p_level"],
                     "result": _yes(stop["white"])})
    return rows


def stop_section(stop: dict[str, Any]) -> str:
    """HTML of why the ladder stopped and of any tie (``Diagnosis.stop``)."""
    reason = stop.get("reason", "")
    nan = float("nan")
    facts = [("reason", f"{reason}: {STOP_WORDS.get(reason, '')}"),
             ("residual RMS / noise floor", f"{stop.get('rms_over_noise', nan):.3g}"),
             ("at the noise floor", "yes" if stop.get("at_noise_floor") else "no"),
             ("white (stopping rule)", "yes" if stop.get("white") else "no"),
             ("strong evidence", f"ΔBIC < {stop.get('strong_delta_bic', nan):g}, "
                                 "plausible, lower cross-validated error"),
             ("tied when ΔBIC differ by less than", f"{stop.get('tie_delta_bic', nan):g}"),
             ("step limit", f"{stop.get('steps_limit', '')}")]
    out = ['<section id="stop"><h2>Why the ladder stopped</h2><table>'
           + "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>"
                     for k, v in facts) + "</table></section>"]
    tie = stop.get("tie") or []
    if tie:
        rows = [{"effect": t["effect"], "form": t.get("variant", ""), "delta_bic": t["delta_bic"],
                 "run that would separate it": t.get("identified_by", "")} for t in tie]
        out.append('<section id="tie"><h2>Tie between candidates</h2><p>These candidates fit '
                   f"within ΔBIC {stop.get('tie_delta_bic', nan):g} of each "
                   "other: this run cannot tell them apart. Record the runs named to separate "
                   "them.</p>" + _table(rows, ["effect", "form", "delta_bic",
                                               "run that would separate it"]) + "</section>")
    else:
        out.append('<section id="tie"><h2>Tie between candidates</h2><p>No tie: no two '
                   "strong candidates were within "
                   f"ΔBIC {stop.get('tie_delta_bic', nan):g} of each other."
                   "</p></section>")
    return "\n".join(out)


def _stage_parts(folder: Path, name: str, run, label: str, comp,
                 written: list[Path]) -> list[str]:
    """One model's heading, worst regions and figures (PNGs saved as ``name_*.png`` and
    appended to ``written``)."""
    fig1 = png_bytes(measured_vs_model(run, comp.predicted_nm, label))
    fig2 = png_bytes(residual_vs_angle(run, comp.residual_nm, comp.noise, label))
    written.append(save_png(fig1, folder / f"{name}_measured.png"))
    written.append(save_png(fig2, folder / f"{name}_residual.png"))
    parts = [f"<h2>{html.escape(label)}: RMS {comp.rms_nm:.3g} N·m, noise floor "
             f"{comp.noise.sd_nm:.3g} N·m</h2>"]
    if comp.worst:
        parts.append("<p>Where it fails:</p><ul>" + "".join(
            f"<li>{html.escape(w)}</li>" for w in comp.worst) + "</ul>")
    for data, alt in ((fig1, "measured vs model"), (fig2, "residual vs angle")):
        b64 = base64.b64encode(data).decode("ascii")
        parts.append(f'<figure><img alt="{alt}" src="data:image/png;base64,{b64}">'
                     f"<figcaption>{html.escape(label)}: {alt}</figcaption></figure>")
    return parts


def write_report(folder: str | Path, run, stages: Sequence[tuple[str, Any]], *,
                 prov: dict[str, Any], ladder: Sequence[dict[str, Any]] = (),
                 candidates: Sequence[dict[str, Any]] = (), summary: Sequence[str] = (),
                 stop: dict[str, Any] | None = None) -> Path:
    """Write PNGs and ``report.html`` into ``folder`` (created if its parent exists).

    Parameters
    ----------
    folder : path
    run : Run
    stages : sequence of (label, Comparison)
        The models to plot, in order (e.g. before and after).
    prov : dict
        Provenance record, embedded in the page.
    ladder, candidates : sequence of dict
        Rows for the ladder and candidate tables.
    summary : sequence of str
        Lines of the summary.
    stop : dict, optional
        Why a diagnosis stopped (``Diagnosis.stop``): the page then shows the
        stopping rule, its whiteness test and any tie.

    Returns
    -------
    Path
        The HTML file.
    """
    folder = Path(folder)
    if not folder.exists():
        if not folder.parent.exists():
            raise InputError("report folder's parent does not exist", path=folder.parent)
    elif not folder.is_dir():
        raise InputError("`folder` must be a folder", path=folder)
    with output_set(folder) as written:
        return _write_page(folder, run, stages, prov, ladder, candidates, summary, stop,
                           written)


def _write_page(folder: Path, run, stages, prov, ladder, candidates, summary, stop,
                written: list[Path]) -> Path:
    """The body of :func:`write_report`, writing into an existing ``folder``."""
    parts = [f"<h1>isocorrect {html.escape(prov.get('command', 'compare'))}: "
             f"{html.escape(public_file_name(Path(run.source).name) if run.source else '')}</h1>"]
    if summary:
        parts.append("<h2>Summary</h2><ul>" + "".join(
            f"<li>{html.escape(s)}</li>" for s in summary) + "</ul>")
    if ladder:
        parts.append("<h2>Model ladder</h2>" + _table(
            ladder, ["model", "added", "rms_nm", "noise_floor_nm", "delta_bic", "cv_rms_nm",
                     "reaches_noise_floor", "params"]))
    if candidates:
        rows = [{**c, "form": c.get("variant", ""),
                 "params": {k: v["value"] for k, v in c["params"].items()}}
                for c in candidates]
        parts.append("<h2>Candidate effects (ranked)</h2>" + _table(
            rows, ["effect", "form", "delta_bic", "cv_rms_nm", "rms_nm", "plausible",
                   "params"]))
    if stop:
        parts.append(stop_section(stop))
    parts.append('<section id="whiteness"><h2>Whiteness test (Ljung–Box)</h2>' + _table(
        whiteness_rows(stages, stop), ["model", "test", "Q", "lags", "p", "samples tested",
                                       "effective n", "level", "result"]) + "</section>")
    for i, (label, comp) in enumerate(stages):
        parts.extend(_stage_parts(folder, f"{i:02d}_{_slug(label)}", run, label, comp,
                                  written))
    parts.append("<h2>Provenance</h2><pre>" + html.escape(
        json.dumps(prov, indent=2, default=str)) + "</pre>")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>isocorrect report</title>"
            "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
            "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;"
            "font-size:13px}th{text-align:left}img{max-width:100%}figure{margin:1em 0}"
            "figcaption{font-size:12px;color:#555}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    out = folder / "report.html"
    atomic_write(out, lambda tmp: tmp.write_text(page, encoding="utf-8"))
    return out


__all__ = ["write_report", "whiteness_rows", "stop_section", "STOP_WORDS"]
