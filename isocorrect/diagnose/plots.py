"""Figures: measured vs model, and the residual vs angle with its binned mean, per condition.

matplotlib is imported lazily with the non-interactive Agg backend, so
importing isocorrect never needs a display.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from isocorrect.diagnose.compare import failure_table
from isocorrect.diagnose.noise import NoiseFloor
from isocorrect.io.write import atomic_write

DIRECTION_COLOURS = {"con": "tab:blue", "ecc": "tab:red", "iso": "tab:green",
                     "passive": "tab:gray", "moving": "tab:purple"}
MAX_PANELS = 12


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def conditions(run) -> list[tuple[float, float]]:
    """(speed °/s, torque level N·m) of every condition with active samples, sorted."""
    active = run.direction != "rest"
    speed = np.where(run.direction == "iso", 0.0, run.speed_dps)
    keys = np.column_stack([np.round(speed[active], 3), np.round(run.torque_level_nm[active], 3)])
    if keys.size == 0:
        return []
    uniq, counts = np.unique(keys, axis=0, return_counts=True)
    pairs = [(float(a), float(b)) for (a, b), c in zip(uniq, counts) if c >= 20]
    return sorted(pairs)[:MAX_PANELS]


def _grid(n: int):
    cols = min(n, 3)
    rows = int(math.ceil(n / cols)) if n else 1
    return rows, max(cols, 1)


def _cond_mask(run, speed, level):
    sp = np.where(run.direction == "iso", 0.0, run.speed_dps)
    return ((np.round(sp, 3) == speed) & (np.round(run.torque_level_nm, 3) == level)
            & (run.direction != "rest"))


def _label(speed, level):
    what = "isometric" if speed == 0 else f"{speed:g} °/s"
    return f"{what}, {level:g} N·m"


def _label_axes(ax, speed, level, ylabel: str) -> None:
    ax.set_title(_label(speed, level), fontsize=9)
    ax.set_xlabel("arm angle α (°)")
    ax.set_ylabel(ylabel)


def _finish(fig, axes, n_used: int, title: str, markerscale: float = 6.0):
    """Blank the unused panels, add legends and the title."""
    for ax in list(axes.flat)[n_used:]:
        ax.axis("off")
    for ax in list(axes.flat)[:n_used]:
        ax.legend(fontsize=7, markerscale=markerscale, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def measured_vs_model(run, predicted_nm, title: str):
    """Measured reading and model reading against angle, one panel per condition."""
    plt = _plt()
    conds = conditions(run)
    rows, cols = _grid(len(conds))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    a = run.alpha_deg
    for ax, (sp, lv) in zip(axes.flat, conds):
        m = _cond_mask(run, sp, lv)
        for d, colour in DIRECTION_COLOURS.items():
            k = m & (run.direction == d)
            if not k.any():
                continue
            ax.plot(a[k], run.reading_nm[k], ".", ms=1.5, color="0.6")
            ax.plot(a[k], predicted_nm[k], ".", ms=1.0, color=colour, label=f"model, {d}")
        _label_axes(ax, sp, lv, "torque reading (N·m)")
    return _finish(fig, axes, len(conds), f"{title}: measured (grey) and model")


def binned_residual(run, residual_nm, noise, bin_deg: float = 15.0):
    """Mean residual and its standard error per condition, direction and angle bin.

    The standard error of a bin of ``n`` samples is the noise SD over the square
    root of its effective independent samples, ``sd / sqrt(max(n / tau, 1))``
    (the failure table's, :func:`isocorrect.diagnose.compare.failure_table`).

    Parameters
    ----------
    run : Run
    residual_nm : ndarray
        Model − measured, N·m, one per sample.
    noise : NoiseFloor
        The run's noise floor (SD and correlation time).
    bin_deg : float
        Angle bin width, deg.

    Returns
    -------
    pandas.DataFrame
        ``direction, speed_dps, torque_level_nm, angle_lo_deg, angle_hi_deg,
        angle_mid_deg, n, mean_nm, se_nm`` (speed 0 for isometric), rest excluded.
    """
    t = failure_table(run, np.asarray(residual_nm, float), noise, bin_deg).copy()
    t["angle_mid_deg"] = 0.5 * (t["angle_lo_deg"] + t["angle_hi_deg"])
    return t[["direction", "speed_dps", "torque_level_nm", "angle_lo_deg", "angle_hi_deg",
              "angle_mid_deg", "n", "mean_nm", "se_nm"]].reset_index(drop=True)


def _noise_of(noise):
    """A NoiseFloor from a NoiseFloor or a bare SD (white noise)."""
    if hasattr(noise, "sd_nm"):
        return noise
    return NoiseFloor(sd_nm=float(noise), method="given", n_pairs=0)


def _bin_means(ax, cells, colour: str, dx: float, label: str) -> float:
    """Binned means ± 1 SE as error bars; the largest |mean| + SE drawn."""
    cells = cells[cells["n"] >= 5]
    if cells.empty:
        return 0.0
    x = cells["angle_mid_deg"].to_numpy() + dx
    m, se = cells["mean_nm"].to_numpy(), cells["se_nm"].to_numpy()
    ax.errorbar(x, m, yerr=se, fmt="o-", ms=3.5, lw=1.2, elinewidth=1.4, capsize=2.5,
                color=colour, mec="black", mew=0.4, zorder=4, label=label)
    return float(np.max(np.abs(m) + se))


def residual_vs_angle(run, residual_nm, noise, title: str, *, bin_deg: float = 15.0):
    """Residual (model − measured) against angle, per condition, against the noise band.

    Each panel shows the samples (faint), the ±1 noise SD band (grey) and, per
    direction, the mean residual of each angle bin with its standard error
    (:func:`binned_residual`), so a leftover of one noise SD stands out from zero.

    Parameters
    ----------
    run : Run
    residual_nm : ndarray
        Model − measured, N·m.
    noise : NoiseFloor or float
        The noise floor (a float: its SD, white noise).
    title : str
    bin_deg : float
        Angle bin width of the means, deg.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    noise = _noise_of(noise)
    sd = float(noise.sd_nm)
    conds = conditions(run)
    rows, cols = _grid(len(conds))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False,
                             sharey=True)
    a = run.alpha_deg
    cells = binned_residual(run, residual_nm, noise, bin_deg)
    dirs = [d for d in DIRECTION_COLOURS if (run.direction == d).any()]
    top = 3.0 * sd
    for ax, (sp, lv) in zip(axes.flat, conds):
        m = _cond_mask(run, sp, lv)
        ax.axhspan(-sd, sd, color="0.88", zorder=0)
        ax.axhline(0, color="0.3", lw=0.7, zorder=1)
        here = cells[(np.round(cells["speed_dps"], 3) == sp)
                     & (np.round(cells["torque_level_nm"], 3) == lv)]
        for i, d in enumerate(dirs):
            k = m & (run.direction == d)
            if not k.any():
                continue
            colour = DIRECTION_COLOURS[d]
            ax.plot(a[k], residual_nm[k], ".", ms=1.0, color=colour, alpha=0.18, zorder=2)
            dx = (i - (len(dirs) - 1) / 2) * 0.08 * bin_deg
            top = max(top, _bin_means(ax, here[here["direction"] == d], colour, dx,
                                      f"{d}: bin mean ± SE"))
        _label_axes(ax, sp, lv, "model − measured (N·m)")
    for ax in axes.flat:
        ax.set_ylim(-1.15 * top, 1.15 * top)
    return _finish(fig, axes, len(conds),
                   f"{title}: residual; dots joined: mean per {bin_deg:g}° bin ± 1 standard "
                   f"error\ngrey band ±1 noise SD ({sd:.3g} N·m)", markerscale=1.0)


def png_bytes(fig, dpi: int = 110) -> bytes:
    """The figure as PNG bytes (and close it)."""
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def save_png(data: bytes, path: str | Path) -> Path:
    """Write PNG bytes atomically."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


__all__ = ["measured_vs_model", "residual_vs_angle", "binned_residual", "png_bytes", "save_png",
           "conditions"]
