"""``isocorrect apply``: correct sessions (one file, several, or whole folders)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.apply_settings import (FLAGS, REWORD, SETTINGS_OPTIONS,
                                           settings_from_options)
from isocorrect.cli.common import (STATE, command_class, err_console, handle_errors, message,
                                   out_console, plugin_effects, register_inputs,
                                   wide_when_piped, worded, worded_record)

HELP = (
    "Correct recorded torque for the joint-axis offset (and gravity, inertia, strap, friction): "
    "corrected torque per sample with error bounds, and per repetition peak torque, angle of "
    "peak, work and power, raw and corrected. INPUT may be files or folders (recursed; outputs "
    "mirror the tree under --out). Give the offset with --calibration FILE, or --offset-cm with "
    "--arm-length-cm and --phi-deg (or --E). Exit codes: 0 ok, 1 some file failed, 2 usage error."
)

#: Extensions apply writes the per-sample table as.
OUT_SUFFIXES = (".csv", ".parquet", ".pq", "")


def register(app: typer.Typer) -> None:
    app.command("apply", help=HELP, cls=command_class())(apply)


@handle_errors(flags=FLAGS, reword=REWORD)
@O.shared_options(SETTINGS_OPTIONS)
def apply(
    inputs: List[str] = typer.Argument(..., metavar="INPUT", help="Session files or folders (one or more); fsspec URLs too (s3://bucket/clinic/, pip install 'isocorrect[remote]')."),
    out: Optional[str] = O.out("Output file (one input), or folder (ends with '/', exists, or several inputs); '-' writes the samples to stdout.", metavar="FILE|FOLDER/"),
    fmt: Optional[str] = O.FORMAT,
    json_: bool = O.JSON,
    force: bool = typer.Option(False, "--force", help="Redo every file of a batch, also those whose outputs are current (newer than the input, same input hash, settings and version in their provenance)."),
    workers: int = typer.Option(1, "--workers", "-j", metavar="N", help="Worker processes for folders and several files."),
    glob: Optional[List[str]] = typer.Option(None, "--glob", metavar="PATTERN", help="File-name pattern for folders (repeatable); default: readable extensions."),
    scheduler: Optional[str] = typer.Option(
        None, "--scheduler", metavar="local|tcp://HOST:PORT",
        help="Run a batch on a Dask cluster (pip install 'isocorrect[dask]'): 'local' starts "
             "one of --workers processes here; tcp://HOST:PORT uses a running scheduler whose "
             "workers see the same folders."),
    report: Optional[str] = typer.Option(None, "--report", metavar="FOLDER", help="Also write the session report of each corrected input into FOLDER (the page 'isocorrect report' makes: NAME_report.html)."),
    **kw,
) -> None:
    from isocorrect.cli import checks
    from isocorrect.errors import UsageError

    if fmt is not None and fmt.lower() not in ("csv", "parquet"):
        raise UsageError(f"--format {fmt!r}: choose csv or parquet")
    checks.at_least("--workers", workers, 1)
    if scheduler is not None and scheduler != "local" and "://" not in scheduler:
        raise UsageError(f"--scheduler {scheduler}: give 'local' or a scheduler address such "
                         "as tcp://HOST:8786")
    _tune_malloc()
    with plugin_effects(kw.pop("effect_file", None)):
        settings = settings_from_options(kw)
        run = dict(out=out, fmt=fmt, json_=json_, force=force, workers=workers, glob=glob,
                   scheduler=scheduler, report=report)
        if _remote_wanted(inputs, out, report):
            _run_remote(inputs, settings, **run)
        else:
            _run([Path(p) for p in inputs], settings, **run)


def _remote_wanted(inputs, out, report) -> bool:
    from isocorrect.io.remote import is_url

    return any(is_url(p) for p in [*inputs, out or "", report or ""])


def _run_remote(inputs, settings, *, out, report, **run) -> None:
    """:func:`_run` on local copies of the URLs among the inputs and outputs
    (:class:`isocorrect.io.remote.Staging`); errors and messages name the URLs."""
    from isocorrect.errors import IsocorrectError, UsageError
    from isocorrect.io import remote

    with remote.Staging() as st:
        try:
            remote_out = out is not None and remote.is_url(out)
            local = [st.input(p, exclude=[out] if remote_out else []) if remote.is_url(p)
                     else Path(p) for p in inputs]
            batch = len(local) > 1 or any(os.path.isdir(p) for p in local)
            for p, q in zip(inputs, local):
                if remote_out and remote.is_url(p) and q.is_dir() and remote.same_folder(p, out):
                    raise UsageError(f"--out {remote.shown_url(out)} is an input folder: the "
                                     "outputs would be written among the inputs; choose "
                                     "another folder (a sub-folder is fine)")
            if remote_out:
                o = st.output(out, folder=batch)
                out = str(o) + ("/" if o.is_dir() else "")
            if report is not None and remote.is_url(report):
                report = str(st.output(report, folder=True))
            try:
                _run(local, settings, out=out, report=report, staging=st, **run)
            finally:
                st.upload_new()  # what a single file or the reports wrote
        except IsocorrectError as exc:
            raise st.reworded(exc) from None


def _run(inputs, settings, *, out, fmt, json_, force, workers, glob, scheduler=None,
         report=None, staging=None) -> None:
    """One file, or a batch (several inputs or a folder); ``staging`` holds the local copies
    of remote inputs and outputs (:func:`_run_remote`)."""
    from isocorrect.errors import InputError, UsageError

    shown = staging.shown if staging is not None else str
    if report is not None and os.path.exists(report) and not os.path.isdir(report):
        raise UsageError(f"--report {shown(report)} is a file; reports go into a folder")
    stdin = [p for p in inputs if str(p) == "-"]
    if stdin and len(inputs) > 1:
        raise UsageError("'-' (standard input) must be the only input")
    for p in inputs:
        if str(p) == "-" or os.path.isdir(p):
            continue
        from isocorrect.io.inputs import check_regular

        if len(inputs) == 1:
            check_regular(p)  # a FIFO or device is refused before anything opens it
        elif not _listed(p):
            raise InputError("no such file or folder", path=p)
    out_is_dir = out is not None and out.endswith(("/", "\\"))
    out_path = None if out is None else Path(out)
    batch = len(inputs) > 1 or any(os.path.isdir(p) for p in inputs)
    if not batch:
        from isocorrect.cli import checks

        checks.out_folder_or_file(out, OUT_SUFFIXES, fmt)
    else:
        code = _run_batch(inputs, settings, out=out_path if out != "-" else "-", fmt=fmt,
                          json_=json_, force=force, workers=workers, glob=glob,
                          scheduler=scheduler, report=report, staging=staging)
        raise typer.Exit(code)
    _run_single(inputs[0], settings, out=out_path, out_is_dir=out_is_dir, fmt=fmt, json_=json_,
                force=force, report=report, shown=shown)


def _listed(p) -> bool:
    """False only when ``p`` is certainly absent (any other problem fails that file alone)."""
    try:
        os.lstat(p)
    except FileNotFoundError:
        return False
    except OSError:
        pass
    return True


def _tune_malloc() -> None:
    """Keep freed memory for reuse (glibc): a correction allocates and drops many
    large arrays, and returning each to the system makes the next one page-fault
    afresh. Saves about a third of the time on a million rows; no-op elsewhere.

    For that reuse to bound the memory as well, every array comes from one heap: one
    malloc arena for all threads (an array a worker thread made is freed into its
    own arena, which the others never reuse), and pyarrow's buffers from the same
    allocator (its own pool keeps what the reader freed apart from numpy's)."""
    if not sys.platform.startswith("linux"):
        return
    if "pyarrow" not in sys.modules:  # read when pyarrow is first imported
        os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-8, 1)  # M_ARENA_MAX: one arena, shared by the threads
        libc.mallopt(-3, 1 << 30)  # M_MMAP_THRESHOLD: large arrays from the heap
        libc.mallopt(-1, 1 << 31)  # M_TRIM_THRESHOLD: do not hand freed memory back at once
        libc.mallopt(-2, 1 << 26)  # M_TOP_PAD: grow the heap in 64 MB steps
    except (OSError, AttributeError):
        pass


# -- one file -----------------------------------------------------------------------------

def _single_target(inp: Path, out: Path | None, fmt: str | None, out_is_dir: bool,
                   include_personal: bool = False) -> Path | None:
    if out is None or str(out) == "-":
        return out
    as_dir = os.path.isdir(out) or out_is_dir  # (an unusable path is refused when written)
    if as_dir:
        from isocorrect.io.atomic import make_output_folder

        make_output_folder(out)
        ext = ".parquet" if (fmt or "").lower() == "parquet" else ".csv"
        from isocorrect.io.privacy import public_file_name

        name = inp.name if include_personal else public_file_name(inp.name)
        stem = "stdin" if str(inp) == "-" else Path(name).stem
        return out / f"{stem}_corrected{ext}"
    return out


def _run_single(inp: Path, settings, *, out, out_is_dir, fmt, json_, force, report=None,
                shown=str) -> None:
    import json

    from isocorrect.cli import render
    from isocorrect.correct.pipeline import correct_file
    from isocorrect.io.write import output_names, write_columns, write_result
    from isocorrect.errors import InputError
    from isocorrect.io.write import check_output_path

    if inp.is_file() and inp.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", path=inp)
    target = _single_target(inp, out, fmt, out_is_dir, settings.include_personal)
    if target is not None and str(target) != "-":
        folder = target.parent if str(target.parent) else Path(".")
        if not folder.exists():
            # a mistyped --out: a usage error, like any other bad option value
            from isocorrect.errors import UsageError

            raise UsageError(f"--out {out}: the output folder {folder} does not exist (create "
                             "it, or end --out with '/' to have a folder made)")
        for o in output_names(target):
            check_output_path(o, [inp])
    res = correct_file(inp, settings)
    data_on_stdout = json_ or (target is not None and str(target) == "-")
    console = err_console() if data_on_stdout else out_console()
    wide_when_piped(console)
    written = []  # written first: a file that cannot be written gets no report, only its error
    if target is not None:
        if str(target) == "-":
            write_columns(res.columns, "-", res.provenance)
        else:
            written = write_result(res, target, fmt)
    if not STATE["quiet"]:
        full = ("the --json output or --out FILE's per-repetition table" if target is None
                else "the --json output" if str(target) == "-"
                else str(output_names(target)[1]))
        render.correction(res, console, full_table=full)
    if written:
        message(f"wrote {shown(written[0])} (per sample) and {shown(written[1])} "
                "(per repetition)")
    if report is not None:
        _reports({Path(): [inp]}, settings, report, shown)
    if json_:
        doc = worded_record(dict(res.summary))
        doc["outputs"] = [shown(w) for w in written]
        doc["repetitions"] = res.rep_records()
        doc["provenance"] = res.provenance
        sys.stdout.write(json.dumps(doc, indent=2, default=str) + "\n")
    if target is None:
        message("next: add --out out/ to write the corrected samples with bounds and the "
                "per-repetition table; a whole folder: isocorrect apply FOLDER --out out/ "
                "--workers 2 (same options)")
    elif str(target) != "-":
        message(f"next: plot {shown(written[0])} (torque_corrected_nm with torque_lo_nm/torque_hi_nm "
                f"against limb_angle_deg), or correct a whole folder: isocorrect apply FOLDER "
                f"--out out/ --workers 2 (same options)")


# -- batches ---------------------------------------------------------------------------

def _reports(groups: dict, settings, folder, shown=str) -> None:
    """The session report of each file into ``folder`` (as ``isocorrect report``): ``groups``
    maps a sub-folder of ``folder`` to the files whose reports go there."""
    from isocorrect.report.session import write_reports

    written = [w for rel, files in groups.items()
               for w in write_reports(files, settings, Path(folder) / rel, words=worded)]
    if not STATE["quiet"]:
        message(f"wrote {len(written)} report(s) under {shown(folder)}/ (open in a browser; "
                "print to PDF for paper)")


def _run_batch(inputs, settings, *, out, fmt, json_, force, workers, glob,
               scheduler=None, report=None, staging=None) -> int:
    """A batch through :func:`isocorrect.batch.files.correct_paths`: a progress bar on a
    terminal, then the table of outcomes, the warnings and the next step."""
    import json

    from isocorrect import batch as B
    from isocorrect.batch.files import correct_paths

    fmt_ = (fmt or "csv").lower()
    show = (not STATE["quiet"]) and sys.stderr.isatty()
    progress = None
    task = None

    def on_start(n):
        nonlocal progress, task
        if show and n:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            progress = Progress(TextColumn("correcting"), BarColumn(), MofNCompleteColumn(),
                                TimeRemainingColumn(), console=err_console(), transient=True)
            progress.start()
            task = progress.add_task("files", total=n)

    def on_progress(o):
        if progress is not None and o.status != "skipped":
            progress.advance(task)

    try:
        outcomes = correct_paths(
            inputs, settings, out=out, fmt=fmt_, force=force, workers=workers,
            scheduler=scheduler, glob=glob, report=report, staging=staging, words=worded,
            on_plan=lambda jobs: register_inputs(j.input for j in jobs), on_start=on_start,
            on_progress=on_progress)
    finally:
        if progress is not None:
            progress.stop()
    shown = staging.shown if staging is not None else str
    for o in outcomes:  # a file's failure and warnings in apply's words
        o.reason = shown(worded(o.reason))
        o.info = worded_record(o.info)
        o.outputs = [shown(x) for x in o.outputs]
    counts = {k: sum(o.status == k for o in outcomes) for k in ("ok", "skipped", "failed")}
    if json_:
        sys.stdout.write(json.dumps({"counts": counts, "files": [o.to_dict() for o in outcomes]},
                                    indent=2) + "\n")
    if not STATE["quiet"]:
        from isocorrect.cli import render

        con = err_console()
        wide_when_piped(con)
        render.batch_table(outcomes, counts, con)
        for line in render.batch_warnings(outcomes):
            message(line)
        message(f"outputs under {shown(out)}/ (<name>_corrected.{fmt_} per sample, "
                f"<name>_corrected_reps.csv per repetition)")
        if counts["failed"]:
            message("next: fix or remove the failed files and run the same command again "
                    "(finished files are skipped)")
    n_int = sum(o.status == "interrupted" for o in outcomes)
    if n_int:
        message(f"interrupted (Ctrl-C): {len(outcomes) - n_int} files done or skipped, {n_int} "
                "not done; run the same command again to finish them")
    code = B.exit_code(outcomes)
    if outcomes.reports and not STATE["quiet"]:
        message(f"wrote {len(outcomes.reports)} report(s) under {shown(report)}/ (open in a "
                "browser; print to PDF for paper)")
    return code
