"""A session report as one self-contained HTML page.

Everything is inside the page: styles, and figures as PNG data URLs
(:mod:`.figures`); nothing is fetched from the network. A print style sheet makes
"print to PDF" give clean A4 pages. The page names the input by its public name
only (:mod:`isocorrect.io.privacy`). See docs/report.md.
"""

from __future__ import annotations

import html
import json
import math
from typing import Any, Iterable, Mapping, Sequence

CSS = """
:root { --ink:#1b1b1b; --mute:#5b5b5b; --line:#d4d4d4; --blue:#1f5fa8; --warn:#8a4b00; }
* { box-sizing: border-box; }
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--ink);
       margin: 0 auto; max-width: 1180px; padding: 20px 28px 40px; background: #fff; }
header { border-bottom: 2px solid var(--blue); margin-bottom: 14px; padding-bottom: 8px; }
h1 { font-size: 22px; margin: 0 0 4px; } h2 { font-size: 17px; margin: 22px 0 8px;
  color: var(--blue); border-bottom: 1px solid var(--line); padding-bottom: 3px; }
.sub { color: var(--mute); font-size: 13px; }
.facts { display: grid; grid-template-columns: repeat(auto-fill, minmax(210px, 1fr));
         gap: 6px 18px; margin: 10px 0; }
.facts div { border-left: 3px solid var(--line); padding-left: 8px; }
.facts b { display: block; font-size: 11px; color: var(--mute); font-weight: 600;
           text-transform: uppercase; letter-spacing: .03em; }
table { border-collapse: collapse; width: 100%; font-size: 12.5px; margin: 6px 0 10px; }
th, td { border-bottom: 1px solid var(--line); padding: 3px 6px; text-align: right; }
th { background: #f2f5f9; font-weight: 600; } td.l, th.l { text-align: left; }
tr.changed td { background: #fff3d6; } tr.assumed td { border-left: 3px solid #e0b040; }
figure { margin: 10px 0 18px; } figure img { width: 100%; height: auto; display: block;
  border: 1px solid var(--line); } figcaption { font-size: 12px; color: var(--mute); }
.warn { color: var(--warn); } ul.warn li { margin: 2px 0; }
.callout { border: 1px solid #e0b040; background: #fff8e6; padding: 8px 12px; margin: 8px 0; }
pre { background: #f6f6f6; border: 1px solid var(--line); padding: 8px; font-size: 11px;
      white-space: pre-wrap; word-break: break-word; }
footer { margin-top: 26px; color: var(--mute); font-size: 11.5px; }
@page { size: A4; margin: 14mm 12mm; }
@media print {
  body { max-width: none; padding: 0; font-size: 11px; }
  h2 { break-after: avoid; } figure, table, .callout { break-inside: avoid; }
  tr { break-inside: avoid; } pre { font-size: 8.5px; }
  a { color: inherit; text-decoration: none; }
}
"""

#: Columns of the per-repetition table: (header, column or (value, lo, hi), decimals).
REP_COLUMNS = (
    ("rep", "rep", 0), ("torque", ["torque_action", "torque_direction"], None),
    ("phase", "phase", None),
    ("°/s", "speed_dps", 0), ("peak raw N·m", "peak_torque_raw_nm", 1),
    ("peak N·m [95 %]", ("peak_torque_nm", "peak_torque_lo_nm", "peak_torque_hi_nm"), 1),
    ("angle of peak °", ["angle_of_peak_joint_deg", "angle_of_peak_limb_file_deg"], 1),
    ("work raw J", "work_raw_j", 1),
    ("work J [95 %]", ("work_j", "work_lo_j", "work_hi_j"), 1),
    ("power raw W", "power_raw_w", 1),
    ("power W [95 %]", ("power_w", "power_lo_w", "power_hi_w"), 1),
)

MEASURE_NAMES = {"hq_conventional": "H:Q conventional (Hcon/Qcon)",
                 "hq_functional": "H:Q functional (Hecc/Qcon)",
                 "lsi": "Limb symmetry index, %", "deficit": "Side-to-side deficit, %"}


def esc(x: Any) -> str:
    """HTML-escaped text of ``x``."""
    return html.escape("" if x is None else str(x), quote=True)


def fmt(x: Any, decimals: int | None = 1) -> str:
    """A number for a table cell ('–' for missing); text as it is."""
    if x is None:
        return "–"
    if decimals is None or isinstance(x, str):
        return str(x)
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "–"
    return f"{v:.{decimals}f}"


def table(headers: Sequence[str], rows: Iterable[Sequence[str]], *, left: int = 0,
          row_class: Sequence[str] | None = None, table_id: str = "") -> str:
    """An HTML table (cells already escaped); the first ``left`` columns left-aligned."""
    cls = [' class="l"' if i < left else "" for i in range(len(headers))]
    head = "".join(f"<th{c}>{h}</th>" for c, h in zip(cls, headers))
    body = []
    for i, row in enumerate(rows):
        rc = f' class="{row_class[i]}"' if row_class and row_class[i] else ""
        body.append(f"<tr{rc}>" + "".join(f"<td{c}>{v}</td>" for c, v in zip(cls, row))
                    + "</tr>")
    tid = f' id="{table_id}"' if table_id else ""
    return f"<table{tid}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _present(x: Any) -> bool:
    """A table value that says something (not missing, not NaN, not blank)."""
    if x is None:
        return False
    if isinstance(x, float):
        return x == x
    return str(x).strip() not in ("", "nan")


def _cell(row, col, decimals) -> str:
    """A cell: a column, (value, lo, hi) as ``v [lo, hi]``, or the first of a list of
    columns that holds a value (the anatomical word, else ccw/cw; the joint's angle, else
    the file's)."""
    if isinstance(col, list):
        col = next((c for c in col if _present(row.get(c))), col[-1])
    if isinstance(col, tuple):
        v, lo, hi = (row.get(c) for c in col)
        return f"{fmt(v, decimals)} [{fmt(lo, decimals)}, {fmt(hi, decimals)}]"
    return fmt(row.get(col), decimals)


def rep_table(reps) -> str:
    """The per-repetition table: raw → corrected peak, angle, work and power with bounds."""
    rows = []
    for _, r in reps.iterrows():
        cells = [esc(_cell(r, col, d)) for _, col, d in REP_COLUMNS]
        if str(r.get("after_set", "")).lower() in ("true", "1"):
            cells[0] += " (after the set)"
        if _present(r.get("row_note")):  # a warning about this repetition, beside it
            cells[0] += f" ({esc(r['row_note'])})"
        rows.append(cells)
    return table([esc(h) for h, _, _ in REP_COLUMNS], rows, left=3, table_id="reps")


def _files(r: dict[str, Any]) -> str:
    """The file(s) a ratio comes from: one name when both peaks are in one file."""
    names = [x for x in (r.get("numerator"), r.get("denominator")) if x]
    text = names[0] if len(set(names)) == 1 else " / ".join(names)
    return text + (f" ({r['note']})" if r.get("note") else "")


def _alternatives(r: dict[str, Any], nd: int) -> str:
    """Beside a call: the call under each alternative assumption that changes it."""
    alts = [a for a in r.get("alternatives", []) if a["call_changed"]]
    return "".join(f'<br><span class="warn alt">{esc(a["label"])}: '
                   f'{esc(fmt(a["corrected"], nd))} ({esc(a["call_corrected"])})</span>'
                   for a in alts)


def _against_variation(r: dict[str, Any]) -> str:
    """The call against the patient's variation between repetitions, in words."""
    v = r.get("call_vs_variation")
    if v == "beyond":
        return " · beyond the patient's variation"
    if v == "within":
        return " · within the patient's variation"
    return ""


def ratio_table(ratios: list[dict[str, Any]]) -> str:
    """The ratios: raw and corrected with bounds, the clinical call of each."""
    if not ratios:
        return '<p class="sub" id="ratios">No ratio: this session has no pair of peaks to ' \
               "compare (H:Q needs flexor and extensor peaks at one speed in one test " \
               "session; side-to-side needs the other side's file of the same test day given " \
               "with it).</p>"
    rows, cls = [], []
    for r in ratios:
        nd = 3 if r["measure"].startswith("hq") else 1
        rows.append([esc(MEASURE_NAMES.get(r["measure"], r["measure"])),
                     esc(" ".join(str(x) for x in (r.get("side"), r.get("muscle"),
                                                   r.get("contraction")) if x)),
                     esc(fmt(r.get("speed_dps"), 0)),
                     esc(f"{fmt(r['raw'], nd)} [{fmt(r['raw_lo'], nd)}, {fmt(r['raw_hi'], nd)}]"),
                     esc(f"{fmt(r['corrected'], nd)} [{fmt(r['corrected_lo'], nd)}, "
                         f"{fmt(r['corrected_hi'], nd)}]"),
                     esc(fmt(r["threshold"], 2 if nd == 3 else 0)),
                     esc(f"{r['call_raw']} → {r['call_corrected']}"
                         + (" (changed)" if r["call_changed"] else "")
                         + (" · bounds straddle" if r["bounds_straddle"] else "")
                         + _against_variation(r))
                     + _alternatives(r, nd),
                     esc(_files(r))])
        assumed = any(a["call_changed"] for a in r.get("alternatives", []))
        cls.append(" ".join(c for c in ("changed" if r["call_changed"] else "",
                                        "assumed" if assumed else "") if c))
    return table(["measure", "side · muscle · contraction", "°/s", "raw [95 %]",
                  "corrected [95 %]", "threshold", "call raw → corrected", "files"],
                 rows, left=2, row_class=cls, table_id="ratios")


#: Columns of the per-set table: (header, corrected key, raw key, decimals).
SET_COLUMNS = (
    ("best rep", "best_rep", "best_rep_raw", 0),
    ("best peak N·m", "best_peak_torque_nm", "best_peak_torque_raw_nm", 1),
    ("mean peak N·m", "mean_peak_torque_nm", "mean_peak_torque_raw_nm", 1),
    ("total work J", "total_work_j", "total_work_raw_j", 1),
    ("work fatigue %", "work_fatigue_pct", "work_fatigue_raw_pct", 1),
    ("peak / body mass % BW", "best_peak_torque_bw_pct", "best_peak_torque_bw_raw_pct", 0),
)

#: The set's variation between repetitions (corrected only): (header, key, decimals).
SET_CV_COLUMNS = (("CV peak %", "peak_torque_cv_pct", 1), ("CV work %", "work_cv_pct", 1))


def set_table(sets: Sequence[Mapping[str, Any]]) -> str:
    """Per set (speed, torque direction, phase): the vendor sheet's numbers, raw → corrected,
    and the patient's variation between its repetitions (CV of peak and work, corrected)."""
    if not sets:
        return '<p class="sub" id="sets">No set: no dynamic repetitions.</p>'
    rows = []
    for st in sets:
        rows.append([esc(f"{st.get('torque_action') or st['torque_direction']} {st['phase']}"),
                     esc(fmt(st["speed_dps"], 0)), esc(st["n_repetitions"])]
                    + [esc(f"{fmt(st.get(raw), d)} → {fmt(st.get(cor), d)}")
                       for _, cor, raw, d in SET_COLUMNS]
                    + [esc(fmt(st.get(key), d)) for _, key, d in SET_CV_COLUMNS])
    return table(["torque · phase", "°/s", "reps"] + [esc(h) for h, _, _, _ in SET_COLUMNS]
                 + [esc(h) for h, _, _ in SET_CV_COLUMNS], rows, left=1, table_id="sets")


def facts_block(items: Mapping[str, Any]) -> str:
    """A grid of labelled facts."""
    return '<div class="facts">' + "".join(
        f"<div><b>{esc(k)}</b>{esc(v)}</div>" for k, v in items.items()) + "</div>"


def figure_block(fig: Mapping[str, str]) -> str:
    """One figure: its image and caption."""
    return (f'<figure id="{esc(fig["id"])}"><img src="{fig["src"]}" alt="{esc(fig["alt"])}">'
            f"<figcaption>{esc(fig['alt'])}.</figcaption></figure>")


def list_block(items: Sequence[str], cls: str = "", empty: str = "none") -> str:
    """A bulleted list, or a line saying there is none."""
    if not items:
        return f'<p class="sub">{esc(empty)}</p>'
    c = f' class="{cls}"' if cls else ""
    return f"<ul{c}>" + "".join(f"<li>{esc(i)}</li>" for i in items) + "</ul>"


def _provenance_rows(prov: Mapping[str, Any]) -> dict[str, str]:
    """The provenance facts a reader checks, in words."""
    model = prov.get("model") or {}
    params = model.get("params") or {}
    inputs = prov.get("inputs") or {}
    rows = {"made by": f"isocorrect {prov.get('tool_version', prov.get('version', '?'))}",
            "made (UTC)": str(prov.get("created_utc", "–")),
            "command": str(prov.get("command", "–"))}
    for name, sha in inputs.items():
        rows[f"input {name}"] = f"SHA-256 {sha}"
    rows["model"] = "+".join(model.get("effects", [])) or "–"
    rows["parameters"] = ", ".join(
        f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
        for k, v in params.items() if v is not None and k != "gravity_table") or "–"
    rows["gravity"] = str(prov.get("gravity_model", "–"))
    if prov.get("calibration_sha256"):
        rows["calibration file"] = f"SHA-256 {prov['calibration_sha256']}"
    frame = prov.get("frame") or {}
    if frame:
        rows["angle frame"] = f"{frame.get('name', '')}: {frame.get('formula', '')}"
    return rows


def provenance_block(prov: Mapping[str, Any]) -> str:
    """How the page was made: a table of the facts a reader checks (tool version, date,
    command, each input's SHA-256, model, parameters, gravity, calibration, angle frame),
    then the whole record as JSON, folded (``<details>``: open it on screen; printed
    folded)."""
    rows = [[esc(k), esc(v)] for k, v in _provenance_rows(prov).items()]
    raw = esc(json.dumps(prov, indent=1, sort_keys=True, default=str))
    return (table(["what", "value"], rows, left=2, table_id="provenance-table")
            + "<details><summary>the whole record (JSON)</summary>"
            f"<pre id='provenance'>{raw}</pre></details>")


def page(*, title: str, subtitle: str, facts: Mapping[str, Any], changes: Sequence[str],
         ratios: list[dict[str, Any]], figures: Sequence[Mapping[str, str]], reps,
         settings: Mapping[str, Any], warnings: Sequence[str], notes: Sequence[str],
         provenance: Mapping[str, Any], footer: str, assumed: Sequence[str] = (),
         sets: Sequence[Mapping[str, Any]] = ()) -> str:
    """The whole page.

    Parameters
    ----------
    title, subtitle : str
    facts : mapping
        Label → value shown at the top (input, side, joint, speeds, calibration...).
    changes : list of str
        Clinical calls the correction changes (a callout at the top).
    ratios : list of dict
        Rows of :mod:`isocorrect.study.ratios`.
    figures : list of dict
        From :func:`isocorrect.report.figures.session_figures`.
    reps : pandas.DataFrame
    settings : mapping
        Label → value of the model, its uncertainty and the calibration used.
    warnings, notes : list of str
    provenance : mapping
        Shown as a readable table (:func:`provenance_block`), the whole record as JSON
        folded beneath it.
    footer : str
    assumed : list of str
        Clinical calls an assumption decides, each with its call under the alternative
        (:func:`isocorrect.correct.assumptions.assumption_calls`): a callout at the top.
    sets : list of dict
        Per-set outcomes (:func:`isocorrect.correct.sets.set_outcomes`).

    Returns
    -------
    str
        The HTML document.
    """
    callout = ""
    if changes:
        callout = ('<div class="callout" id="changes"><b>The correction changes a clinical '
                   "call:</b>" + list_block(changes) + "</div>")
    if assumed:
        callout += ('<div class="callout" id="assumed"><b>A clinical call rests on an '
                    "unconfirmed or default assumption (see the warnings); under the "
                    "alternative it is another:</b>" + list_block(assumed) + "</div>")
    body = [
        f"<header><h1>{esc(title)}</h1><div class='sub'>{esc(subtitle)}</div></header>",
        facts_block(facts), callout,
        "<h2>Ratios</h2>", ratio_table(ratios),
        "<h2>Torque–angle curves</h2>", "".join(figure_block(f) for f in figures),
        "<h2>Per set</h2>",
        '<p class="sub">The repetitions of one speed, torque direction and phase: raw → '
        "corrected. Work fatigue = (work of the first third − work of the last third) / work "
        "of the first third × 100, for sets of 9 repetitions or more.</p>", set_table(sets),
        "<h2>Per repetition</h2>",
        '<p class="sub">Peak torque, angle of peak (the limb\'s joint angle where the joint is '
        "known, e.g. knee flexion with 0 = full extension; else the file's frame), work and "
        "mean power; raw, then corrected with its bounds.</p>", rep_table(reps),
        "<h2>Settings and calibration</h2>", facts_block(settings),
        "<h2>Warnings</h2>", list_block(warnings, "warn", "No warning."),
        "<h2>Notes</h2>", list_block(notes, "", "No note."),
        "<h2>Provenance</h2>", provenance_block(provenance),
        f"<footer>{esc(footer)}</footer>",
    ]
    return document(title, subtitle, body)


def document(title: str, subtitle: str, body: Sequence[str]) -> str:
    """A whole self-contained page: the style sheet, a policy that lets it fetch nothing
    (images are data URLs), and ``body`` (HTML parts, joined)."""
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; "
            "img-src data:; style-src 'unsafe-inline'\">"
            f"<title>{esc(title)} – {esc(subtitle)}</title><style>{CSS}</style></head>"
            f"<body>{''.join(body)}</body></html>\n")


__all__ = ["page", "document", "rep_table", "ratio_table", "set_table", "MEASURE_NAMES", "table",
           "esc", "fmt", "CSS", "provenance_block"]
