"""The model ladder: the sequence of models tried, and how the error fell.

One row per model: effects, fitted parameters, residual RMS, ΔBIC against
the first model (same n_eff for all, see :mod:`.diagnose`), cross-validated
RMS on held-out repetitions, and whether it reaches the noise floor.
"""

from __future__ import annotations

from typing import Any, Sequence


def ladder_rows(steps: Sequence) -> list[dict[str, Any]]:
    """Rows of a ladder from :class:`~isocorrect.diagnose.diagnose.Step` objects."""
    return [s.row() for s in steps]


def ladder_text(rows: Sequence[dict[str, Any]]) -> str:
    """A plain-text table of the ladder (fixed width, no colour)."""
    head = f"{'model':<28s} {'RMS N·m':>8s} {'×floor':>7s} {'ΔBIC':>9s} {'CV RMS':>8s}  parameters"
    lines = [head, "-" * len(head)]
    for r in rows:
        floor = r.get("noise_floor_nm") or float("nan")
        params = ", ".join(f"{k}={_fmt(v)}" for k, v in r["params"].items())
        lines.append(f"{r['model']:<28s} {r['rms_nm']:8.3f} {r['rms_nm'] / floor:7.2f} "
                     f"{r['delta_bic']:9.1f} {_fmt(r['cv_rms_nm'], 3):>8s}  {params}")
    return "\n".join(lines)


def _fmt(v, digits: int = 4) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    if x != x:
        return "n/a"
    return f"{x:.{digits}g}"


def ladder_document(rows: Sequence[dict[str, Any]], prov: dict[str, Any]) -> dict[str, Any]:
    """The JSON document ``--ladder FILE`` writes."""
    return {"ladder": list(rows), "provenance": prov}


__all__ = ["ladder_rows", "ladder_text", "ladder_document"]
