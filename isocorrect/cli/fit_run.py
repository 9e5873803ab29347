"""What ``compare`` and ``diagnose`` share: the options' names, their checks, reading the
run and building its models, the provenance, the extra outputs and the JSON document."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from isocorrect.cli.common import message, parse_pairs, parse_set

#: Library parameters → the options of compare and diagnose.
FLAGS = {"arm_length_m": ("--arm-length-cm", 100), "fs_hz": "--fs", "extra_free": "--free",
         "folder": "--report"}



def check_common(o: SimpleNamespace, run_path: Path) -> None:
    """The values of the options compare and diagnose share (:data:`O.FIT_RUN_OPTIONS`),
    checked before the run is read."""
    from isocorrect.cli import checks
    from isocorrect.io.write import check_output_path

    checks.positive("--bin-deg", o.bin_deg)
    checks.positive("--arm-length-cm", o.arm_length_cm)
    checks.sampling_rate("--fs", o.fs)
    if o.ladder is not None:
        checks.output_suffix(o.ladder, (".json",), "--ladder")
        check_output_path(o.ladder, [run_path])
    if o.report is not None:
        from isocorrect.io.atomic import check_output_folder

        check_output_folder(o.report)


def setup(run_path: Path, specs: list[str], o: SimpleNamespace):
    """Read the run and build its models from the shared options ``o``: (run,
    [(model, fixed)], values, plugins)."""
    from isocorrect.physics.effects.registry import load_effects
    from isocorrect.diagnose.run import load_run
    from isocorrect.diagnose.workflow import build_models

    plugins = load_effects(o.effect_file or [])
    values = parse_set(o.set_)
    if "arm_length_m" in values and o.arm_length_cm is not None:
        from isocorrect.errors import UsageError

        raise UsageError("give the arm length once: --arm-length-cm or --set arm_length_m")
    if o.arm_length_cm is not None:
        values["arm_length_m"] = o.arm_length_cm / 100.0
    models = build_models(specs, values, plugins)
    run = load_run(run_path, angle_frame=o.angle_frame,
                   columns=parse_pairs(o.column, "--column"),
                   units=parse_pairs(o.unit, "--unit"), fs_hz=o.fs)
    return run, models, values, plugins


def provenance(command: str, run, model, **extra):
    """The provenance of what compare and diagnose write."""
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.write import provenance as make

    return make(command=command, inputs={public_file_name(Path(run.source).name): run.sha256},
                model=model.describe(), **extra)


def diagnose_hint(run_path: Path, spec: str, set_, free, effect_files,
                  arm_length_cm=None) -> str:
    """``next: isocorrect diagnose RUN --model SPEC ...`` with the user's own options."""
    from shlex import quote

    parts = ["isocorrect diagnose", quote(str(run_path)), "--model", quote(spec)]
    if arm_length_cm is not None:
        parts += ["--arm-length-cm", f"{arm_length_cm:g}"]
    for v in set_ or []:
        parts += ["--set", quote(v)]
    for v in free or []:
        parts += ["--free", quote(v)]
    for f in effect_files or []:
        parts += ["--effect-file", quote(str(f))]
    return "next: " + " ".join(parts) + "   # which effect is missing?"


def write_extras(ladder, report, run, stages, rows, prov, summary, candidates=None,
                 stop=None) -> None:
    """The ladder JSON and the HTML report, where asked for."""
    from isocorrect.diagnose.ladder import ladder_document
    from isocorrect.io.write import to_plain, write_json

    if ladder is not None:
        write_json(to_plain(ladder_document(rows, prov), nan_to_none=True), ladder)
        message(f"wrote {ladder}")
    if report is not None:
        from isocorrect.diagnose.report import write_report

        kw = {} if candidates is None else {"candidates": candidates}
        if stop is not None:
            kw["stop"] = stop
        out = write_report(report, run, stages, prov=prov, ladder=rows, summary=summary, **kw)
        message(f"wrote {out} and its PNG figures")


def print_json(doc) -> None:
    """A JSON document on stdout (NaN as null), its warnings and notes in the command's
    words (:func:`~isocorrect.cli.common.worded_record`)."""
    import json
    import sys

    from isocorrect.cli.common import worded_record
    from isocorrect.io.write import to_plain

    doc = worded_record(to_plain(doc, nan_to_none=True))
    sys.stdout.write(json.dumps(doc, indent=2, default=str) + "\n")
