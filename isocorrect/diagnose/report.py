"""One self-contained HTML report (PNGs embedded) plus the PNG files.

``write_report(folder, run, stages, ...)`` writes, for each stage (a model
tried: before and after the added effect), ``NN_<model>_measured.png`` and
``NN_<model>_residual.png``, and ``report.html`` holding the same images
inline (base64), the ladder, the candidate ranking, the worst regions and
the provenance record. Every file is written atomically.
"""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path
from typing import Any, Sequence

from isocorrect.errors import InputError
from isocorrect.io.privacy import public_file_name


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


def write_report(folder: str | Path, run, stages: Sequence[tuple[str, Any]], *,
                 prov: dict[str, Any], ladder: Sequence[dict[str, Any]] = (),
                 candidates: Sequence[dict[str, Any]] = (), summary: Sequence[str] = ()) -> Path:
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

    Returns
    -------
    Path
        The HTML file.
    """
    from isocorrect.diagnose.plots import measured_vs_model, png_bytes, residual_vs_angle, save_png
    from isocorrect.io.write import atomic_write

    folder = Path(folder)
    if not folder.exists():
        if not folder.parent.exists():
            raise InputError("report folder's parent does not exist", path=folder.parent)
        folder.mkdir()
    elif not folder.is_dir():
        raise InputError("--report must be a folder", path=folder)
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
        rows = [{**c, "params": {k: v["value"] for k, v in c["params"].items()}}
                for c in candidates]
        parts.append("<h2>Candidate effects (ranked)</h2>" + _table(
            rows, ["effect", "delta_bic", "cv_rms_nm", "rms_nm", "plausible", "params"]))
    for i, (label, comp) in enumerate(stages):
        name = f"{i:02d}_{_slug(label)}"
        fig1 = png_bytes(measured_vs_model(run, comp.predicted_nm, label))
        fig2 = png_bytes(residual_vs_angle(run, comp.residual_nm, comp.noise.sd_nm, label))
        save_png(fig1, folder / f"{name}_measured.png")
        save_png(fig2, folder / f"{name}_residual.png")
        parts.append(f"<h2>{html.escape(label)}: RMS {comp.rms_nm:.3g} N·m, noise floor "
                     f"{comp.noise.sd_nm:.3g} N·m</h2>")
        if comp.worst:
            parts.append("<p>Where it fails:</p><ul>" + "".join(
                f"<li>{html.escape(w)}</li>" for w in comp.worst) + "</ul>")
        for data, alt in ((fig1, "measured vs model"), (fig2, "residual vs angle")):
            b64 = base64.b64encode(data).decode("ascii")
            parts.append(f'<img alt="{alt}" src="data:image/png;base64,{b64}">')
    parts.append("<h2>Provenance</h2><pre>" + html.escape(
        json.dumps(prov, indent=2, default=str)) + "</pre>")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>isocorrect report</title>"
            "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
            "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:2px 6px;"
            "font-size:13px}img{max-width:100%}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    out = folder / "report.html"
    atomic_write(out, lambda tmp: tmp.write_text(page, encoding="utf-8"))
    return out


__all__ = ["write_report"]
