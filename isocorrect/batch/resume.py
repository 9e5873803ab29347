"""Resuming a batch: whether a file's earlier outputs are current, and if not, why.

Outputs are current when they are newer than their input and their provenance records the
same input (SHA-256), settings and tool version (docs/guarantees.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from isocorrect import __version__
from isocorrect.io.write import file_sha256, read_provenance, verify_output

if TYPE_CHECKING:
    from isocorrect.batch.jobs import Job


def stale_reason(job: Job, settings=None) -> str | None:
    """Why ``job`` must be (re)done, or None when its outputs are current.

    Current means: both outputs exist, are at least as new as the input, their
    provenance records the input's SHA-256, the tool version, and (``settings``
    given) the same :meth:`ApplySettings.fingerprint_sha256`, and each output is
    still the file that was written (size and SHA-256 recorded in its sidecar,
    :func:`isocorrect.io.write.verify_output`).

    Returns
    -------
    str or None
        ``""`` when there are no earlier outputs (a first run), a short reason
        (``"settings changed (E, phi_deg)"``, ``"input changed"``...) when
        earlier outputs are out of date, None when they are current.
    """
    outs = job.outputs
    present = [o.exists() for o in outs]
    if not any(present):
        return ""
    if not all(present):
        return "an earlier output is missing"
    try:
        t_in = job.input.stat().st_mtime
        if any(o.stat().st_mtime < t_in for o in outs):
            return "input newer than its outputs"
        provs = [read_provenance(o) for o in outs]
    except (OSError, ValueError):
        return "earlier outputs unreadable"
    if any(p.get("tool") != "isocorrect" for p in provs):
        return "earlier outputs have no provenance"
    versions = {str(p.get("version")) for p in provs}
    if versions != {__version__}:
        return f"made by isocorrect {', '.join(sorted(versions))}, this is {__version__}"
    if settings is not None:
        want = settings.fingerprint_sha256()
        if any(p.get("settings_sha256") is None for p in provs):
            return "earlier outputs do not record their settings"
        if any(p.get("settings_sha256") != want for p in provs):
            return "settings changed" + _changed(provs[0].get("settings"),
                                                 settings.fingerprint())
    try:
        h = file_sha256(job.input)
    except OSError:
        return "input unreadable"
    if any(list((p.get("inputs") or {}).values()) != [h] for p in provs):
        return "input changed"
    for o, p in zip(outs, provs):
        bad = verify_output(o, p)
        if bad:
            return f"an earlier output is not as written ({bad})"
    return None


def _changed(old, new) -> str:
    """`` (E, phi_deg)``: the settings (parameters by name) that differ, for a reason."""
    if not isinstance(old, dict):
        return ""
    keys = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict) and k in ("params", "sd"):
            keys += [n if k == "params" else f"SD of {n}" for n in sorted(set(a) | set(b))
                     if a.get(n) != b.get(n)]
        else:
            keys.append(k)
    return f" ({', '.join(keys)})" if keys else ""


def up_to_date(job: Job, settings=None) -> bool:
    """True when the outputs of ``job`` are current (:func:`stale_reason` is None)."""
    return stale_reason(job, settings) is None
