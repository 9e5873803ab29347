"""Figures of a session report: PNG images as data URLs, drawn with matplotlib.

- :func:`curve_figure`: torque against angle for each repetition of one torque
  direction, raw (dashed) and corrected with its band;
- :func:`time_figure`: the whole session against time, raw and corrected.

Angles are in the file's own frame (the one its software shows); raw torque is
drawn against the arm angle, corrected torque against the limb angle. Torque is
drawn as its magnitude in the movement's direction, so both directions read
upwards. See docs/report.md.
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

#: Panels per row in a per-repetition grid.
PANELS_PER_ROW = 5
#: Resolution of the images (dots per inch): sharp in print at their size.
DPI = 130

RAW_COLOR = "#7a7a7a"
CORRECTED_COLOR = "#1f5fa8"
BAND_COLOR = "#9cc0e8"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def png_data_url(fig) -> str:
    """A matplotlib figure as a ``data:image/png;base64,...`` URL (the figure is closed).

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    str
    """
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _movement_rows(samples, movement: int) -> dict[str, np.ndarray]:
    sel = samples["movement"].to_numpy() == movement
    cols = ("angle_file_deg", "limb_angle_file_deg", "torque_raw_nm", "torque_corrected_nm",
            "torque_lo_nm", "torque_hi_nm", "phase")
    return {c: samples[c].to_numpy()[sel] for c in cols}


def _draw_movement(ax, m: dict[str, np.ndarray], sign: float) -> None:
    active = m["phase"] != "rest"
    keep = active if active.sum() >= 2 else np.ones_like(active)
    lo, hi = sign * m["torque_lo_nm"][keep], sign * m["torque_hi_nm"][keep]
    beta = m["limb_angle_file_deg"][keep]
    order = np.argsort(beta, kind="stable")
    if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
        ax.fill_between(beta[order], np.minimum(lo, hi)[order], np.maximum(lo, hi)[order],
                        color=BAND_COLOR, alpha=0.6, linewidth=0, label="95 % band")
    ax.plot(m["angle_file_deg"][keep], sign * m["torque_raw_nm"][keep], "--", color=RAW_COLOR,
            linewidth=1.0, label="raw")
    ax.plot(beta, sign * m["torque_corrected_nm"][keep], "-", color=CORRECTED_COLOR,
            linewidth=1.4, label="corrected")


def curve_figure(samples, reps, direction: str, title: str, level: float = 0.95) -> str:
    """Torque–angle curves of one torque direction, one panel per repetition.

    Parameters
    ----------
    samples : pandas.DataFrame
        ``CorrectionResult.samples``.
    reps : pandas.DataFrame
        ``CorrectionResult.reps``.
    direction : str
        ``cw`` or ``ccw``.
    title : str
        Figure title (e.g. "Extensors (ccw)").
    level : float
        Coverage of the band (for the legend).

    Returns
    -------
    str
        A PNG data URL; "" when the file has no movement in that direction.
    """
    plt = _pyplot()
    rows = reps[reps["torque_direction"].astype(str) == direction]
    if len(rows) == 0:
        return ""
    n = len(rows)
    ncol = min(n, PANELS_PER_ROW)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(11.0, 2.5 * nrow + 0.6), sharey=True,
                             squeeze=False)
    sign = -1.0 if direction == "cw" else 1.0
    for ax, (_, r) in zip(axes.flat, rows.iterrows()):
        _draw_movement(ax, _movement_rows(samples, int(r["movement"])), sign)
        ax.set_title(f"rep {int(r['rep'])} · {r['phase']} · {float(r['speed_dps']):g} °/s",
                     fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, linewidth=0.3, alpha=0.6)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("torque, N·m", fontsize=8)
    for ax in axes[-1, :]:
        ax.set_xlabel("angle (file frame), °", fontsize=8)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    labels = [f"{level:.0%} band" if lab == "95 % band" else lab for lab in labels]
    fig.legend(handles, labels, loc="upper right", fontsize=8, ncol=3, frameon=False,
               bbox_to_anchor=(1.0, 1.0))
    fig.suptitle(title, x=0.01, y=0.995, ha="left", va="top", fontsize=10, fontweight="bold")
    fig.tight_layout()  # leaves the suptitle's height free at the top, where the legend sits
    return png_data_url(fig)


def time_figure(samples) -> str:
    """The whole session against time: raw and corrected torque, and the arm angle.

    Parameters
    ----------
    samples : pandas.DataFrame

    Returns
    -------
    str
        A PNG data URL.
    """
    plt = _pyplot()
    t = samples["time_s"].to_numpy()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11.0, 3.4), sharex=True,
                                 gridspec_kw={"height_ratios": (2.2, 1.0)})
    a1.plot(t, samples["torque_raw_nm"].to_numpy(), color=RAW_COLOR, linewidth=0.7,
            label="raw")
    a1.plot(t, samples["torque_corrected_nm"].to_numpy(), color=CORRECTED_COLOR,
            linewidth=0.8, label="corrected")
    a1.set_ylabel("torque, N·m", fontsize=8)
    a1.legend(fontsize=8, frameon=False, ncol=2, loc="upper right")
    a2.plot(t, samples["angle_file_deg"].to_numpy(), color="#444444", linewidth=0.8)
    a2.set_ylabel("angle, °", fontsize=8)
    a2.set_xlabel("time, s", fontsize=8)
    for ax in (a1, a2):
        ax.tick_params(labelsize=7)
        ax.grid(True, linewidth=0.3, alpha=0.6)
    fig.tight_layout()
    return png_data_url(fig)


def session_figures(samples, reps, joint: str | None, level: float = 0.95) -> list[dict[str, Any]]:
    """Every figure of a report: the session against time, then one per direction.

    Returns
    -------
    list of dict
        ``id``, ``title``, ``src`` (a data URL), ``alt``.
    """
    names = ({"ccw": "Extensors (ccw torque)", "cw": "Flexors (cw torque)"} if joint == "knee"
             else {"ccw": "Counter-clockwise torque", "cw": "Clockwise torque"})
    out = [{"id": "fig-time", "title": "The session", "src": time_figure(samples),
            "alt": "raw and corrected torque and the arm angle against time"}]
    for d in ("ccw", "cw"):
        src = curve_figure(samples, reps, d, names[d], level)
        if src:
            out.append({"id": f"fig-{d}", "title": names[d], "src": src,
                        "alt": f"{names[d]}: torque against angle per repetition, raw and "
                               f"corrected with the {level:.0%} band"})
    return out


__all__ = ["curve_figure", "time_figure", "session_figures", "png_data_url"]
