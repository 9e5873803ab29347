"""What the commands print for people: the tables and lines of the human output.

Each function takes a library result and a console (or a ``print``-like callable) and
writes words; nothing here computes. Directions are named as a clinician names them
where the angle-frame preset knows the joint (extension/flexion...), ccw/cw elsewhere.
Imported when a command runs, never at start-up.
"""

from __future__ import annotations

import math

from rich.table import Table
from rich.text import Text

from isocorrect.cli.common import message, worded
from isocorrect.io.frames import direction_words, joint_angle_label

#: Largest number of repetitions the terminal table shows (first and last halves).
MAX_TABLE_REPS = 30


def fmt(x, nd: int = 1) -> str:
    """A number with ``nd`` decimals, or ``—`` for none or not finite."""
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def sd_text(x: float, decimals: int) -> str:
    """An SD with ``decimals`` decimals, or two significant digits when that would print 0."""
    text = f"{x:.{decimals}f}"
    return f"{x:.2g}" if x > 0 and float(text) == 0 else text


# -- apply: one file ----------------------------------------------------------------------

def gravity_text(gravity_model, p) -> str:
    """The gravity part of the model line."""
    if gravity_model == "table_in_reading":
        return ", gravity: the file's own table removed from the reading (no limb mass used)"
    mass = float(p.get("limb_mass_kg", 0.0) or 0.0)
    if not gravity_model or (gravity_model == "perfect" and mass <= 0):
        return ", gravity perfect (the ergometer removed the limb's weight: none modelled)"
    if mass <= 0:
        return f", gravity {gravity_model}, no limb mass (the limb's weight is not removed)"
    return (f", limb {mass:.2f} kg at {p['limb_com_m'] * 100:.1f} cm, gravity "
            f"{gravity_model}")


def correction(res, console, full_table: str) -> None:
    """The human report of one corrected file (``full_table``: where every repetition is)."""
    s = res.summary
    p = s["model"]["params"]
    unc = s["uncertainty"]
    sdv = unc.get("sd", {})
    fr = s["frame"] or {}
    words = direction_words(fr.get("name"))
    rate = s["sampling_rate_hz"]
    rate = (f"at {rate:.0f} Hz" if rate is not None and math.isfinite(rate)
            else "(no time: sample by sample)")
    console.print(f"{s['input']}: {s['n_samples']} samples {rate}, "
                  f"dialect {s['dialect']}, angle frame {fr.get('name', 'model')}")
    console.print(
        f"model {'+'.join(s['model']['effects'])}: E = {p['E']:.4f}"
        + (f" ± {sd_text(sdv['E'], 4)}" if "E" in sdv else "")
        + f", φ = {p['phi_deg']:.1f}°"
        + (f" ± {sd_text(sdv['phi_deg'], 1)}°" if "phi_deg" in sdv else "")
        + gravity_text(s["gravity_model"], p)
        + f"; correction factor {s['correction_factor_range'][0]:.3f}–"
          f"{s['correction_factor_range'][1]:.3f}")
    noise = "unknown" if unc["noise_nm"] is None else f"{unc['noise_nm']:.2f} N·m"
    console.print(f"noise {noise} ({worded(unc['noise_source'])}); "
                  f"{int(unc['level'] * 100)} % bounds: median half-width "
                  f"{fmt(s['median_bound_halfwidth_nm'], 2)} N·m; repetitions from "
                  f"{s['segmentation']}")
    console.print(worded(s["bounds_scope"]))
    joint = joint_angle_label(fr.get("name")) or joint_angle_label(fr.get("joint"))
    frame_txt = fr.get("description") or fr.get("name", "model")
    where = (f"as {joint}; the file's own angle is in the tables" if joint
             else f"in the file's frame ({frame_txt})")
    console.print(f"angle of peak β {where}; work ∫C dθ over the "
                  "arm angle α raw, over the limb angle β corrected")
    rep_table(rep_rows(res.rep_columns), console, level=float(unc["level"]), words=words,
              full_table=full_table)
    for rr in s["ratios"]:
        console.print(f"{words[1]}/{words[0]} peak ratio at {rr['speed_dps']:g} °/s "
                      f"({rr['cw_phase']}/{rr['ccw_phase']}): raw "
                      f"{rr['ratio_cw_ccw_raw']:.3f} → corrected {rr['ratio_cw_ccw']:.3f} "
                      f"[{rr['lo']:.3f}, {rr['hi']:.3f}]")
    for st in s.get("sets", []):
        console.print(set_line(st, words))
    variation(s.get("variation", []), console, words)
    for n in s["notes"]:  # notes and warnings are messages: stderr, whatever the data does
        message(f"note: {worded(n)}")
    for w in s["warnings"]:
        message(f"warning: {worded(w)}")


class PlainTable(Table):
    """A table of plain cells that keeps its labels: text from files, options and messages
    (a file name, ``pip install 'isocorrect[c3d]'``) is printed as it is, never read as rich
    markup; so is the title."""

    def __init__(self, title=None, **kw):
        super().__init__(title=Text(title) if isinstance(title, str) else title, **kw)
        self.labels: list[str] = []

    def add_row(self, *cells, **kw):
        self.labels.append(str(cells[0]))
        super().add_row(*(Text(str(c)) for c in cells), **kw)


def _joint_or_file_angle(r: dict) -> float:
    """The limb's angle of peak as the joint's clinical angle, else in the file's frame."""
    v = r.get("angle_of_peak_joint_deg")
    return v if v is not None and math.isfinite(float(v)) else r["angle_of_peak_limb_file_deg"]


def _true(value) -> bool:
    """A flag read from a table (bool, or its text in a CSV read back)."""
    return value is True or str(value).lower() in ("true", "1")


def set_line(st: dict, words: tuple[str, str] = ("ccw", "cw")) -> str:
    """One set's vendor-sheet numbers, raw → corrected
    (:func:`isocorrect.correct.sets.set_outcomes`)."""
    named = {"ccw": words[0], "cw": words[1]}
    text = (f"set {named.get(st['torque_direction'], st['torque_direction'])} {st['phase']} "
            f"{st['speed_dps']:g} °/s, {st['n_repetitions']} rep(s): best rep "
            f"{st['best_rep_raw']} → {st['best_rep']}, best peak "
            f"{fmt(st['best_peak_torque_raw_nm'])} → {fmt(st['best_peak_torque_nm'])} N·m, mean "
            f"peak {fmt(st['mean_peak_torque_raw_nm'])} → {fmt(st['mean_peak_torque_nm'])} N·m, "
            f"total work {fmt(st['total_work_raw_j'])} → {fmt(st['total_work_j'])} J")
    if st.get("work_fatigue_pct") is not None:
        text += (f", work fatigue {fmt(st['work_fatigue_raw_pct'])} → "
                 f"{fmt(st['work_fatigue_pct'])} %")
    if "best_peak_torque_bw_pct" in st:
        text += (f", peak/body mass {fmt(st['best_peak_torque_bw_raw_pct'], 0)} → "
                 f"{fmt(st['best_peak_torque_bw_pct'], 0)} % BW")
    return text


def variation(rows, console, words: tuple[str, str] = ("ccw", "cw")) -> None:
    """The repetition-to-repetition variation lines (:mod:`isocorrect.correct.variation`):
    per direction, speed and contraction, the SD and CV of the corrected peak and work."""
    named = {"ccw": words[0], "cw": words[1]}
    shown = [r for r in rows if r.get("n_repetitions", 0) >= 2]
    if not shown:
        return
    console.print("variation between repetitions (the subject's, not in the bounds): SD, CV")
    for r in shown:
        speed = "" if r["speed_dps"] is None else f" {r['speed_dps']:g} °/s"
        console.print(
            f"  {named.get(r['torque_direction'], r['torque_direction'])}{speed} {r['phase']}, "
            f"{r['n_repetitions']} reps: peak {fmt(r.get('peak_torque_sd_nm'))} N·m, "
            f"{fmt(r.get('peak_torque_cv_pct'))} %; work {fmt(r.get('work_sd_j'))} J, "
            f"{fmt(r.get('work_cv_pct'))} %")


def rep_cells(r: dict, words: tuple[str, str] = ("ccw", "cw")) -> dict[str, str]:
    """One movement's printed values (never cut: the layout adapts to the width)."""
    named = {"ccw": words[0], "cw": words[1]}
    phase = r["phase"] + (f" ({r['mode']})" if r.get("mode") and r["mode"] != r["phase"] else "")
    return {
        "rep": str(r["rep"]) + (" (after set)" if _true(r.get("after_set")) else ""),
        "torque": named.get(r["torque_direction"], r["torque_direction"]),
        "motion": named.get(r["motion_direction"], r["motion_direction"]),
        "phase": phase, "speed": fmt(r["speed_dps"], 0),
        "peak_raw": fmt(r["peak_torque_raw_nm"]), "peak": fmt(r["peak_torque_nm"]),
        "peak_b": f"[{fmt(r['peak_torque_lo_nm'])}, {fmt(r['peak_torque_hi_nm'])}]",
        "angle": fmt(_joint_or_file_angle(r)),
        "work_raw": fmt(r["work_raw_j"]), "work": fmt(r["work_j"]),
        "work_b": f"[{fmt(r['work_lo_j'])}, {fmt(r['work_hi_j'])}]",
        "power": f"{fmt(r['power_raw_w'])} → {fmt(r['power_w'])}",
    }


class _Rows:
    """The per-movement columns as a sequence of row dicts, each made only when read (a
    long session prints a few of its thousands of rows)."""

    def __init__(self, columns: dict):
        self._cols = columns
        keys = list(columns)
        self._n = len(columns[keys[0]]) if keys else 0

    def __len__(self) -> int:
        return self._n

    def _row(self, i: int) -> dict:
        out = {}
        for k, col in self._cols.items():
            v = col[i]
            v = v.item() if hasattr(v, "item") else v
            out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
        return out

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._row(j) for j in range(*i.indices(self._n))]
        return self._row(i if i >= 0 else self._n + i)


def rep_rows(columns: dict) -> _Rows:
    """Rows of a correction's per-movement columns (``CorrectionResult.rep_columns``)."""
    return _Rows(columns)


def shown_records(records, limit: int = MAX_TABLE_REPS) -> tuple[list, list, int]:
    """The first and last repetitions a terminal shows, and how many lie between them.

    Returns
    -------
    (head, tail, left_out)
        All records in ``head`` (``tail`` empty, 0 left out) when there are at most
        ``limit``; else the first and last ``limit // 2`` and the count left out.
    """
    if len(records) <= limit:
        return list(records), [], 0
    half = max(limit // 2, 1)
    return list(records[:half]), list(records[-half:]), len(records) - 2 * half


def _table_width(cells: list[dict], cols) -> int:
    """The width a rich table of ``cols`` needs for ``cells`` (one space of padding each
    side of a column, one character per rule), without measuring every cell with rich."""
    from rich.cells import cell_len

    total = 1
    for head, key in cols:
        total += 3 + max([cell_len(head), *(cell_len(c[key]) for c in cells)])
    return total


def rep_table(records, console, level: float = 0.95,
              words: tuple[str, str] = ("ccw", "cw"), full_table: str = "") -> None:
    """The per-movement outcomes in the layout that fits the console without cutting
    a number: the full table; without the motion and power columns; or, narrower
    than that (an 80-column terminal), two plain lines per movement. A long session
    shows its first and last repetitions and says how many were left out and where
    the full table is (``full_table``)."""
    pct = f"{level * 100:g} %"
    head, tail, left_out = shown_records(records)
    cells = [rep_cells(r, words) for r in head]
    tail_cells = [rep_cells(r, words) for r in tail]
    gap = (f"… {left_out} repetitions left out here (first and last shown); every one is in "
           f"{full_table or 'the --json output'}") if left_out else ""
    layouts = (
        [("rep", "rep"), ("torque", "torque"), ("motion", "motion"), ("phase", "phase"),
         ("°/s", "speed"), ("peak raw", "peak_raw"), (f"peak N·m [{pct}]", "peak+"),
         ("at β°", "angle"), ("work raw", "work_raw"), (f"work J [{pct}]", "work+"),
         ("power raw→corr W", "power")],
        [("rep", "rep"), ("torque", "torque"), ("phase", "phase"), ("°/s", "speed"),
         ("peak raw", "peak_raw"), (f"peak N·m [{pct}]", "peak+"), ("at β°", "angle"),
         ("work raw", "work_raw"), (f"work J [{pct}]", "work+")],
    )
    title = f"per repetition: raw → corrected [{pct} bounds]"

    def row(c, cols):
        return [c[k] for _, k in cols]

    for c in cells + tail_cells:
        c["peak+"], c["work+"] = f"{c['peak']} {c['peak_b']}", f"{c['work']} {c['work_b']}"
    for cols in layouts:
        if _table_width(cells + tail_cells, cols) > console.width:
            continue
        t = PlainTable(title=title, title_justify="left")
        for name, _ in cols:
            t.add_column(name, justify="left" if name in ("torque", "motion", "phase")
                         else "right", no_wrap=True)
        for c in cells:
            t.add_row(*row(c, cols))
        if left_out:
            t.add_row(*(["…"] * len(cols)), end_section=True)
        for c in tail_cells:
            t.add_row(*row(c, cols))
        console.print(t)
        if gap:
            console.print(gap)
        return
    console.print(f"per repetition, raw → corrected [{pct} bounds]:")
    for c in cells + ([None] if left_out else []) + tail_cells:
        if c is None:
            console.print(gap)
            continue
        console.print(f"rep {c['rep']} {c['torque']} {c['phase']} {c['speed']} °/s: peak "
                      f"{c['peak_raw']} → {c['peak']} N·m {c['peak_b']} at β {c['angle']}°")
        console.print(f"    work {c['work_raw']} → {c['work']} J {c['work_b']}; "
                      f"mean power {c['power']} W")


# -- apply: a batch -----------------------------------------------------------------------

def batch_table(outcomes, counts: dict, console) -> None:
    """One line per file of a batch: status and detail."""
    t = PlainTable(title=f"{len(outcomes)} files: {counts['ok']} ok, {counts['skipped']} "
                    f"skipped, {counts['failed']} failed", title_justify="left")
    for c in ("file", "status", "detail"):
        t.add_column(c)
    for o in outcomes:
        detail = o.reason
        if o.status == "ok" and "max_peak_nm" in o.info:
            detail += (f"; largest peak {o.info['max_peak_raw_nm']:.1f} → "
                       f"{o.info['max_peak_nm']:.1f} N·m")
        t.add_row(o.label, o.status, detail)
    console.print(t)


def _names(labels: list[str], shown: int = 4) -> str:
    """File labels as words: all of a few, else the first ones and how many more."""
    if len(labels) <= shown:
        return ", ".join(labels)
    return ", ".join(labels[:shown]) + f" and {len(labels) - shown} more"


def batch_warnings(outcomes) -> list[str]:
    """The warnings of a batch, one line per kind of warning.

    One that every corrected file has in the same words (from the options, e.g. an
    implausible value) is said once for all; one that several files have (the same code,
    or the same words where a warning has no code) is said once with the count and the
    files, in its words when they are the same, else in the first file's words with a
    pointer to each file's own values. The outcomes' warnings are already in the command's
    words (``apply`` words them once, for ``--json`` too).
    """
    ok = [o for o in outcomes if o.status == "ok"]
    common = set(ok[0].info.get("warnings", [])) if len(ok) > 1 else set()
    for o in ok[1:]:
        common &= set(o.info.get("warnings", []))
    lines = [f"warning: all {len(ok)} corrected files: {w}" for w in sorted(common)]
    groups: dict[str, list[tuple[str, str]]] = {}
    for o in outcomes:
        words = o.info.get("warnings", [])
        codes = o.info.get("warning_codes") or [None] * len(words)
        for w, code in zip(words, codes):
            if not (o.status == "ok" and w in common):
                groups.setdefault(code or w, []).append((o.label, w))
    for items in groups.values():
        labels = list(dict.fromkeys(label for label, _ in items))
        texts = list(dict.fromkeys(w for _, w in items))
        if len(labels) == 1:
            lines.extend(f"warning: {labels[0]}: {w}" for w in texts)
        elif len(texts) == 1:
            lines.append(f"warning: {len(labels)} files ({_names(labels)}): {texts[0]}")
        else:
            lines.append(f"warning: {len(labels)} files ({_names(labels)}), each with its own "
                         f"values (see --json or each file's provenance); {items[0][0]}: "
                         f"{items[0][1]}")
    return lines


# -- compare and diagnose -----------------------------------------------------------------

def comparison(c, out) -> None:
    """One model's fit to a run: parameters, residual against the noise floor, whiteness,
    where it fails and what the residual looks like."""
    from isocorrect.diagnose.compare import fit_params

    out(f"model {c.model.spec}: {len(c.fit.free)} free parameter(s) fitted on {c.fit.n} samples "
        f"(effective {c.fit.n_eff:.0f})")
    for name, p in fit_params(c.fit).items():
        flag = "" if p["plausible"] else (f"   NOT PLAUSIBLE (range {p['plausible_range'][0]:g}"
                                          f"…{p['plausible_range'][1]:g})")
        unit = "" if p["unit"] == "1" else f" {p['unit']}"
        if not p.get("determined", True):
            out(f"  {name:<22s} = {p['value']:.5g}{unit}   (undetermined by this run){flag}")
            continue
        out(f"  {name:<22s} = {p['value']:.5g} ± {p['stderr']:.2g}{unit}   "
            f"[95%: {p['ci95'][0]:.5g}, {p['ci95'][1]:.5g}]{flag}")
    nf = c.noise
    out(f"residual RMS {c.rms_nm:.3g} N·m; noise floor {nf.sd_nm:.3g} N·m "
        f"({nf.method}{', lower bound' if nf.lower_bound else ''}); "
        f"{c.ratio:.2f}× the noise floor"
        + (" — reaches it" if c.reaches_floor else ""))
    w = c.whiteness
    if w["q"] == w["q"]:
        p = "p < 0.001" if w["p_value"] < 1e-3 else f"p = {w['p_value']:.3f}"
        every = "all samples" if w["step"] == 1 else f"one sample in {w['step']}"
        out(f"whiteness (Ljung–Box on {every}, {w['lags']} lags): "
            f"Q = {w['q']:.0f}, {p}: {'white' if w['white'] else 'NOT white (structure left)'}")
    if c.worst:
        out("where it fails (model − measured, mean per cell):")
        for line in c.worst:
            out(f"  {line}")
    if c.signature is not None and c.signature.words:
        out("what the residual looks like:")
        for line in c.signature.words:
            out(f"  {line}")
    for n in c.notes:
        out(f"note: {worded(n)}")


def limb_angle_fit(spec: str, res: dict, out) -> None:
    """A limb-angle fit of the offset: RMS and parameters."""
    out(f"limb-angle fit of {spec}: RMS {res['rms_deg']:.3g}°")
    for k, p in res["params"].items():
        out(f"  {k:<10s} = {p['value']:.5g} ± {p['stderr']:.2g}  "
            f"[95%: {p['ci95'][0]:.5g}, {p['ci95'][1]:.5g}]")


def candidates(d, out) -> None:
    """The ranked candidate effects of a diagnosis, its words and its ladder."""
    from isocorrect.diagnose.compare import interval_text
    from isocorrect.diagnose.ladder import ladder_text

    out("candidate effects (ranked; ΔBIC < −10 is strong evidence):")
    out(f"  {'effect':<16s} {'ΔBIC':>9s} {'CV RMS':>8s} {'RMS':>8s}  plausible  fitted")
    for c in d.candidates:
        if c.fit is None:
            out(f"  {c.label:<16s} fit failed: {worded(str(c.error))}")
            continue
        new = {k: v for k, v in c.params.items() if k not in ("E", "phi_deg")}
        shown = ", ".join(f"{k} = {v['value']:.4g} {interval_text(v)}" for k, v in new.items())
        # an effect that fits to nothing (every interval holds zero) is absent, not implausible
        absent = bool(new) and all(v["ci95"][0] <= 0 <= v["ci95"][1] for v in new.values())
        verdict = "yes" if c.plausible else ("no effect" if absent else "NO")
        out(f"  {c.label:<16s} {c.delta_bic:9.1f} {c.cv_rms_nm:8.3f} {c.rms_nm:8.3f}  "
            f"{verdict:<9s}  {shown}")
    out("")
    for line in d.words:
        out(worded(line))
    out("")
    out(ladder_text([s.row() for s in d.steps]))


# -- estimate-offset ---------------------------------------------------------------------

def calibration_report(est, bins: int = 8) -> str:
    """What ``estimate-offset`` found: E, d, φ with intervals, gravity, residual by angle."""
    u = est.residual_unit
    E_lo, E_hi = est.E_interval
    d_lo, d_hi = est.d_interval_cm
    p_lo, p_hi = est.phi_interval_deg
    lines = [
        f"method       {est.method} ({est.n_samples} samples, {est.n_eff:.0f} effective; "
        f"95 % intervals by {est.uncertainty})",
        f"E            {100 * est.E:.2f} %   [{100 * E_lo:.2f}, {100 * E_hi:.2f}]",
        f"d            {est.d_cm:.2f} cm  [{d_lo:.2f}, {d_hi:.2f}]   (l_e = "
        f"{100 * est.arm_length_m:.1f} cm)",
        f"phi          {est.phi_deg:.1f}°   [{p_lo:.1f}, {p_hi:.1f}]   (model frame: x horizontal, "
        "y up, counter-clockwise)",
        f"in words     {est.anatomy_words()}",
        "             (knee set-up: +x anterior = direction the extended shank points, "
        "+y superior)",
    ]
    if est.mgl_nm is not None:
        lo, hi = est.mgl_interval_nm
        lines.append(f"m·g·l_G      {est.mgl_nm:.3f} N·m  [{lo:.3f}, {hi:.3f}]")
    g = est.gravity
    if g:
        from isocorrect.calibrate.estimate import GRAVITY_WORDS
    if g.get("modelled"):
        words = GRAVITY_WORDS[g["model"]]
        if g["model"] == "weigh":
            words += f" at {g['weigh_angle_deg']:g}°"
        if g.get("fitted"):
            lines.append(f"gravity      m·g·l_G fitted; {words}")
        else:
            lines.append(f"gravity      limb {g['limb_mass_kg']:g} kg at "
                         f"{100 * g['limb_com_m']:g} cm (m·g·l_G = {g['mgl_nm']:.2f} N·m, held)")
            lines.append(f"             {words}")
    elif g:
        lines.append("gravity      NOT modelled (no --limb-mass-kg/--limb-com-cm): a "
                     f"{g['example_limb_mass_kg']:g} kg limb at {100 * g['example_limb_com_m']:g} cm")
        lines.append(f"             would leave up to {g['example_peak_nm']:.2g} N·m and move E by "
                     f"{100 * g['example_dE']:+.2f} % points, φ by {g['example_dphi_deg']:+.1f}°")
        lines.append(f"             (assuming {GRAVITY_WORDS[g['example_model']]})")
    lines.append(f"corr(E, φ)   {est.correlation:+.3f}")
    ratio = est.residual_rms / est.noise_floor if est.noise_floor > 0 else float("nan")
    lines.append(f"residual     RMS {est.residual_rms:.3g} {u}; noise floor {est.noise_floor:.3g} "
                 f"{u} (ratio {ratio:.2f})")
    lines.append("")
    lines.append(f"residual (model − measured, {u}) by arm angle:")
    lines.append(f"  {'angle, deg':>16}  {'n':>6}  {'mean':>9}  {'rms':>9}")
    for row in est.residual_table(bins):
        lines.append(f"  {row['lo_deg']:7.1f} … {row['hi_deg']:6.1f}  {row['n']:6d}  "
                     f"{row['mean']:+9.3f}  {row['rms']:9.3f}")
    return "\n".join(lines)


# -- effects ------------------------------------------------------------------------------

def _range_text(pl) -> str:
    if pl and isinstance(pl[0], str):
        return " | ".join(pl)
    if not pl or pl == [None, None]:
        return "any"
    lo = "…" if pl[0] is None else format(pl[0], "g")
    hi = "" if pl[1] is None else format(pl[1], "g")
    return f"{lo} … {hi}"


def effect_catalogue(rows: list[dict], console) -> None:
    """The effect catalogue as a table (names never cut; the meaning column wraps)."""
    t = PlainTable(title="isocorrect effect catalogue (give a value as in 'isocorrect apply … "
                    "--set NAME=VALUE'; simulate, compare and diagnose too)",
              title_justify="left")
    t.add_column("effect", no_wrap=True)
    t.add_column("parameter", no_wrap=True, min_width=max(len(r["parameter"]) for r in rows))
    t.add_column("unit", no_wrap=True)
    t.add_column("default", no_wrap=True)
    t.add_column("plausible")
    t.add_column("meaning", ratio=1)
    for r in rows:
        t.add_row(r["effect"], r["parameter"], r["unit"], str(r["default"]),
                  _range_text(r["plausible"]), r["meaning"])
    console.print(t)


# -- inspect ------------------------------------------------------------------------------

def _fmt_range(r, unit="", digits=4):
    return f"{r[0]:.{digits}g} … {r[1]:.{digits}g}{(' ' + unit) if unit else ''}"


def session_info(info: dict, con) -> None:
    """What ``inspect`` found in a file, one labelled line per item."""
    t = PlainTable(show_header=False, box=None, pad_edge=False)
    t.add_column(style="bold")
    t.add_column()
    dialect = info["dialect"]
    if not info["verified"]:
        dialect += "  (NOT VERIFIED against a real export)"
    t.add_row("dialect", dialect)
    cols = ", ".join(f"{r}: {c} [{info['units'].get(r, '-')}]" for r, c in info["columns"].items()
                     if r in info["units"])
    t.add_row("columns", cols)
    fr = info["frame"]
    words = direction_words(fr.get("name"))
    t.add_row("angle frame", f"{fr.get('name')}: {fr.get('formula', '')}  "
                             f"(sign {fr.get('sign'):+g}, zero {fr.get('zero_deg'):g}°)")
    if fr.get("description"):
        t.add_row("", fr["description"])
    t.add_row("samples", f"{info['samples']}  at {info['sampling_rate_hz']:.6g} Hz, "
                         f"{info['duration_s']:.4g} s" if info["duration_s"] is not None
              else f"{info['samples']}  (no time: sample by sample)")
    reps = info["repetitions"]
    t.add_row("repetitions", f"{reps if reps is not None else '?'}  ({info['repetitions_from']})")
    stated = info.get("repetitions_stated") or {}
    if stated:
        t.add_row("stated", "; ".join(f"{v} by {k}" for k, v in stated.items()))
    t.add_row("phases", ", ".join(f"{k} {v}" for k, v in info["phases"].items()))
    t.add_row("angle (file)", _fmt_range(info["angle_file_deg"], "deg"))
    t.add_row("angle (model)", _fmt_range(info["angle_model_deg"], "deg"))
    t.add_row("velocity", _fmt_range(info["velocity_deg_s"], "deg/s (model)"))
    positive = "counter-clockwise" if words[0] == "ccw" else f"counter-clockwise = {words[0]}"
    t.add_row("torque", _fmt_range(info["torque_nm"], f"N·m (model, + {positive})"))
    gc = info["gravity_corrected"]
    t.add_row("gravity corrected", {True: "yes", False: "no", None: "unknown"}[gc])
    gt = info["gravity_table"]
    if gt:
        t.add_row("gravity table", f"{gt['points']} points, G_erg {gt['torque_min_nm']:.3g} … "
                                   f"{gt['torque_max_nm']:.3g} N·m (model frame)")
        chk = gt.get("check")
        if chk:
            words = {"rule confirmed": "the side rule's mapping fits the passive movement",
                     "another mapping fits": "another mapping than the side rule's fits",
                     "none fits": "no mapping fits the passive movement",
                     "no passive segment": "not checked (no passive movement in the file)"}
            t.add_row("table check", words.get(chk["verdict"], chk["verdict"])
                      + (f" ({chk['n_passive']} samples, passive RMS "
                         f"{chk['rms_raw_nm']:.1f} N·m)" if chk["n_passive"] and
                         chk["verdict"] != "no passive segment" else ""))
    else:
        t.add_row("gravity table", "none")
    if info["reference_torque"] or info["limb_angle"]:
        t.add_row("known truth", ", ".join(k for k in ("reference_torque", "limb_angle")
                                           if info[k]))
    md = info["metadata"]
    for key in ("side", "program", "speeds_dps", "protocol_name", "anatomical_zero_deg",
                "speed_sense"):
        if md.get(key) not in (None, "", []):
            t.add_row(key.replace("_", " "), str(md[key]))
    if "personal" in md:
        for k, v in md["personal"].items():
            t.add_row(f"personal: {k}", str(v))
    if info["provenance_command"]:
        t.add_row("written by", f"isocorrect {info['provenance_command']}")
    # The path goes on a line of its own, never wrapped: a reader can copy it whole.
    width = max(len(x) for x in t.labels)
    t.columns[0].min_width = width
    con.print(Text(f"{'file':<{width}}  {info['source']}"), soft_wrap=True)
    con.print(t)
    for w in info["warnings"]:
        con.print(Text(f"warning: {worded(w)}"))
