"""The progress page: one self-contained, printable HTML page of a patient's change across
visits (``isocorrect progress --report DIR``).

Per side, muscle group, contraction and speed: a plot of peak torque across the visits, raw
and corrected with its 95 % bounds, and the band of the smallest real difference around the
baseline; then every change with its call (those the correction changes first, in a callout),
and what each visit assumed (its calibration, gravity handling and warnings). Nothing is
fetched from the network: figures are PNG data URLs. See docs/commands/progress.md.
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from isocorrect import __version__
from isocorrect.io.write import atomic_write
from isocorrect.study.peaks import z_of
from isocorrect.study.progress import (IMPROVED, NO_CHANGE, NOT_JUDGED, WORSE, Progress,
                                       call_change_sentences)
from isocorrect.study.visits import Setup, VisitValue
from isocorrect.report import figures as F
from isocorrect.report import html as H

#: The page's file name in the report folder.
PAGE_NAME = "progress.html"

_MEASURE_WORDS = {"peak_torque": "peak torque", "work": "work", "peak_per_kg": "peak / body mass",
                  "hq_conventional": "H:Q conventional", "hq_functional": "H:Q functional",
                  "lsi": "LSI"}


def series_figure(values: Sequence[VisitValue], srd: float, level: float, title: str) -> str:
    """Peak torque across visits: raw (grey), corrected with its bounds (blue), and the SRD
    band around the baseline (shaded), as a PNG data URL.

    Parameters
    ----------
    values : list of VisitValue
        One series, in visit order (the first is the baseline).
    srd : float
        The smallest real difference of the change to the last visit (NaN: no band).
    level : float
        Coverage of the bounds (1.96 σ at 0.95).
    title : str
    """
    plt = F.pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 3.0))
    x = list(range(len(values)))
    z = z_of(level)
    base = values[0].value
    if math.isfinite(srd):
        ax.axhspan(base - srd, base + srd, color=F.BAND_COLOR, alpha=0.35, lw=0,
                   label="baseline ± SRD")
    ax.plot(x, [v.raw for v in values], "o--", color=F.RAW_COLOR, label="raw")
    ax.errorbar(x, [v.value for v in values], yerr=[z * v.sd for v in values], fmt="o-",
                color=F.CORRECTED_COLOR, capsize=4, label=f"corrected [{level:.0%}]")
    ax.set_xticks(x, [v.visit for v in values])
    ax.set_ylabel("N·m")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return F.png_data_url(fig)


def _figures(result: Progress) -> list[dict[str, str]]:
    """One figure per series of peak torque with at least two visits."""
    series: dict[tuple, list[VisitValue]] = {}
    for v in result.values:
        if v.measure == "peak_torque":
            series.setdefault(v.series, []).append(v)
    out = []
    for i, (key, vs) in enumerate(sorted(series.items(), key=lambda kv: str(kv[0]))):
        if len(vs) < 2:
            continue
        vs = sorted(vs, key=lambda v: v.visit)
        base = next((b["visit"] for b in result.visits if b["subject"] == key[0]
                     and b["baseline"]), vs[0].visit)
        vs = [v for v in vs if v.visit >= base] or vs
        last = [r for r in result.changes if r["measure"] == "peak_torque"
                and r["comparison"] == "baseline"
                and (r["subject"], r["side"], r["joint"], r["muscle"], r["contraction"],
                     r["speed_dps"]) == (key[0], key[1], key[2], key[4], key[5], key[6])]
        # the band of the change to the latest visit (rows are ordered call changes first)
        srd = max(last, key=lambda r: r["to_visit"])["srd"] if last else math.nan
        title = f"{vs[0].side} {vs[0].muscle} {vs[0].contraction}, {vs[0].speed_dps:g} °/s"
        out.append({"id": f"series-{i}", "src": series_figure(vs, srd, result.level, title),
                    "alt": f"Peak torque across visits, {title}: raw, corrected with "
                           f"{result.level:.0%} bounds, baseline ± SRD"})
    return out


def _grid(figures: list[dict[str, str]]) -> str:
    """The figures two a row (one on a narrow screen), or a line saying there is none."""
    if not figures:
        return '<p class="sub">No series with two visits.</p>'
    return ('<div style="display:grid;grid-template-columns:repeat(auto-fill,minmax(420px,1fr));'
            'gap:0 16px">' + "".join(H.figure_block(f) for f in figures) + "</div>")


def _nd(r: dict[str, Any]) -> int:
    return 3 if r["measure"].startswith("hq") else 2 if r["measure"] == "peak_per_kg" else 1


def change_table(rows: list[dict[str, Any]]) -> str:
    """Every change: raw and corrected values and %, the bounds, the SRD and the calls."""
    if not rows:
        return ('<p class="sub" id="changes">No change: no series has two visits (a change '
                "needs the same side, muscle, contraction and speed on two test days).</p>")
    body, cls = [], []
    for r in rows:
        nd = _nd(r)
        body.append([H.esc(_MEASURE_WORDS.get(r["measure"], r["measure"])),
                     H.esc(f"{r['side']} · {r['muscle']} · {r['contraction']}"),
                     H.esc(H.fmt(r["speed_dps"], 0)),
                     H.esc(f"{r['from_visit']} → {r['to_visit']}"),
                     H.esc(f"{H.fmt(r['from_raw'], nd)} → {H.fmt(r['to_raw'], nd)} "
                           f"({H.fmt(r['change_raw_pct'])} %)"),
                     H.esc(f"{H.fmt(r['from_value'], nd)} → {H.fmt(r['to_value'], nd)}"),
                     H.esc(f"{H.fmt(r['change_pct'])} % [{H.fmt(r['change_pct_lo'])}, "
                           f"{H.fmt(r['change_pct_hi'])}]"),
                     H.esc(f"{H.fmt(r['srd_pct'])} %"),
                     H.esc(f"{r['call_raw']} → {r['call']}"
                           + (" (changed by the correction)" if r["call_changed"] else "")),
                     H.esc(r["reason"])])
        cls.append("changed" if r["call_changed"] else "")
    return H.table(["measure", "side · muscle · contraction", "°/s", "visits",
                    "raw (change)", "corrected", "change [95 %]", "SRD", "call raw → corrected",
                    "why"], body, left=2, row_class=cls, table_id="changes")


def _setup_text(s: Setup) -> str:
    if not math.isfinite(s.E):
        return f"calibration {s.calibration_id} (E and φ not in a study table)"
    sd_e = f" ± {s.E_sd:.3f}" if math.isfinite(s.E_sd) else ""
    sd_p = f" ± {s.phi_sd_deg:.0f}" if math.isfinite(s.phi_sd_deg) else ""
    arm = f", arm {s.arm_length_m * 100:.0f} cm (offset {s.E * s.arm_length_m * 100:.1f} cm)" \
        if math.isfinite(s.arm_length_m) else ""
    return f"E = {s.E:.3f}{sd_e}, φ = {s.phi_deg:.0f}{sd_p}°{arm}; calibration {s.calibration_id}"


def visit_table(result: Progress, words: Callable[[str], str] = str) -> str:
    """What each visit assumed: per file, its set-up calibration, gravity and warnings."""
    body = []
    for v in result.visits:
        for src, s in v["setups"].items():
            body.append([H.esc(v["visit"] + (" (baseline)" if v["baseline"] else "")),
                         H.esc(src), H.esc(_setup_text(s)), H.esc(s.gravity_model),
                         H.list_block([words(w) for w in s.warnings], "warn", "none")])
    return H.table(["visit", "file", "set-up (offset)", "gravity", "warnings"], body, left=5,
                   table_id="visits")


def provenance_table(inputs: Mapping[str, str], when: str) -> str:
    """How the page was made: the tool, the time, and each input's SHA-256."""
    rows = [["made by", f"isocorrect {__version__} (progress)"], ["made (UTC)", when]]
    rows += [[f"input {name}", f"SHA-256 {sha or 'unknown'}"] for name, sha in inputs.items()]
    return H.table(["what", "value"], [[H.esc(a), H.esc(b)] for a, b in rows], left=2,
                   table_id="provenance-table")


def progress_page(result: Progress, *, created_utc: str | None = None,
                  words: Callable[[str], str] = str,
                  inputs: Mapping[str, str] | None = None) -> str:
    """The progress page of ``result``.

    Parameters
    ----------
    result : Progress
    created_utc : str, optional
        The page's date (default: now).
    words : callable, optional
        Rewords each warning and note for the page (the command line names its options).
    inputs : mapping, optional
        Input public name → SHA-256, shown as the page's provenance.

    Returns
    -------
    str
    """
    when = created_utc or _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    changed = call_change_sentences(result.changes)
    callout = ('<div class="callout" id="call-changes"><b>The correction changes a call</b> '
               "(the set-up moved between visits, or the corrected repetitions vary otherwise "
               "than the raw ones: each SRD is given)" + H.list_block(changed) + "</div>"
               if changed else "")
    subjects = sorted({v["subject"] for v in result.visits})
    calls = [r["call"] for r in result.changes if r["comparison"] == "baseline"]
    facts = {"subject": ", ".join(subjects) or "–",
             "visits": ", ".join(dict.fromkeys(v["visit"] for v in result.visits)) or "–",
             "baseline": ", ".join(v["visit"] for v in result.visits if v["baseline"]) or "–",
             "improved / worse / no detectable change / not judged":
                 f"{calls.count(IMPROVED)} / {calls.count(WORSE)} / {calls.count(NO_CHANGE)} / "
                 f"{calls.count(NOT_JUDGED)}",
             "bounds": f"{result.level:.0%}"}
    body = [
        "<header><h1>Progress across visits</h1><div class='sub'>Has this patient improved? "
        "Change beyond the measurement's bounds and the smallest real difference (SRD), with "
        "each visit's set-up corrected.</div></header>", H.facts_block(facts), callout,
        "<h2>Peak torque across visits</h2>",
        _grid(_figures(result)),
        "<h2>Changes</h2>",
        '<p class="sub">A change is called improved or worse when it exceeds the SRD and its '
        "95 % bounds, measurement and repeatability combined, exclude zero. Bounds: the peaks' "
        "corrected bounds of each visit (sensor noise and that visit's calibration). SRD = "
        "1.96·√2·SEM from the clinic's test–retest figure where given; else from this "
        "patient's within-session variation (the SD of the repetitions; Student's t for their "
        "few degrees of freedom in place of 1.96), which is not a test–retest study.</p>", change_table(result.changes),
        "<h2>What each visit assumed</h2>", visit_table(result, words),
        "<h2>Warnings and notes</h2>",
        H.list_block([f"{getattr(n, 'kind', None) or 'note'}: {words(n)}" for n in result.notes],
                     "", "None."),
        "<h2>Provenance</h2>", provenance_table(inputs or {}, when),
        f"<footer>isocorrect {H.esc(__version__)} · page made {H.esc(when)} UTC</footer>"]
    return H.document("Progress across visits", facts["visits"], body)


def write_progress_page(result: Progress, out_dir: Path, words: Callable[[str], str] = str,
                        inputs: Mapping[str, str] | None = None) -> Path:
    """Write :data:`PAGE_NAME` into ``out_dir`` (made if missing), atomically; ``inputs``
    (public name → SHA-256) as its provenance."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = progress_page(result, words=words, inputs=inputs)
    return atomic_write(out_dir / PAGE_NAME, lambda tmp: tmp.write_text(text, encoding="utf-8"))


__all__ = ["progress_page", "write_progress_page", "series_figure", "change_table",
           "visit_table", "PAGE_NAME"]
