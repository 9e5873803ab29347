"""What ``isocorrect apply`` does for a folder, several files or URLs, as one library call.

:func:`correct_paths` checks the inputs and the output folder, plans every job (the output
tree mirrors the inputs; two inputs that would write one output are refused), creates and
probes the output folder, runs the batch (worker processes or a Dask cluster, resuming what
is current), and writes each corrected session's report page when asked. Progress comes
through callbacks, so a terminal, a notebook or a web service shows it its own way.

>>> from isocorrect.batch.files import correct_paths                    # doctest: +SKIP
>>> outcomes = correct_paths(["clinic/"], settings, out="corrected/", workers=2)
>>> [o.status for o in outcomes]                                         # doctest: +SKIP
['ok', 'ok', 'skipped']
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from isocorrect.batch.jobs import Job, Outcome, shown_label
from isocorrect.batch.runner import check_out_folder, discover, plan, run_batch
from isocorrect.errors import InputError, UsageError
from isocorrect.io.atomic import check_output_folder, make_output_folder
from isocorrect.report.session import write_reports


class Outcomes(list):
    """The outcome of every job, in the jobs' order, and the report pages written
    (:attr:`reports`: empty unless reports were asked for and the batch finished)."""

    reports: list[Path]

    def __init__(self, items: Iterable[Outcome] = (), reports: Sequence[Path] = ()):
        super().__init__(items)
        self.reports = list(reports)


def plan_paths(inputs: Sequence[str | Path], out: str | Path, *, glob: Sequence[str] | None = None,
               fmt: str = "csv", include_personal: bool = False, staging=None) -> list[Job]:
    """The jobs of a batch: each folder scanned (``glob`` patterns), each file planned, the
    output tree under ``out`` (a folder per input folder when there are several).

    Parameters
    ----------
    inputs : sequence of path
        Files and folders.
    out : path
        The output folder (it may not exist yet).
    glob : sequence of str, optional
        File-name patterns for folders (default: the readable extensions).
    fmt : {"csv", "parquet"}
    include_personal : bool
        Keep the subject's name in output names.
    staging : isocorrect.io.remote.Staging, optional
        Local copies of remote folders: the files a scan chose are fetched.

    Returns
    -------
    list of Job

    Raises
    ------
    UsageError
        No output folder, ``out`` is a file or lies among the inputs, two inputs would
        write one output.
    InputError
        No readable file.
    """
    if out is None or str(out) == "-":
        raise UsageError("a folder or several inputs need `out` FOLDER (outputs mirror the tree)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"`out` {out} is a file; a batch needs a folder")
    paths = [Path(p) for p in inputs]
    check_out_folder(paths, out)
    jobs: list[Job] = []
    for p in paths:
        if os.path.isdir(p):
            files = discover(p, glob, exclude=[out])
            if staging is not None:  # a remote folder: fetch the files chosen
                staging.fetch_inputs(files)
            jobs.extend(plan(files, out / p.resolve().name if len(paths) > 1 else out, root=p,
                             fmt=fmt, include_personal=include_personal))
    loose = [p for p in paths if not os.path.isdir(p)]
    if loose:
        jobs.extend(plan(loose, out, fmt=fmt, include_personal=include_personal))
    seen: dict[Path, Path] = {}
    for j in jobs:
        if j.output in seen:
            raise UsageError(f"{shown_label(str(seen[j.output]), include_personal)} and "
                             f"{shown_label(str(j.input), include_personal)} would both write "
                             f"{j.output}")
        seen[j.output] = j.input
    if not jobs:
        raise InputError("no readable files found (see `glob`)", path=paths[0] if paths else out)
    return jobs


def report_groups(jobs: Sequence[Job], outcomes: Sequence[Outcome],
                  out: Path) -> dict[Path, list[Path]]:
    """The inputs whose report pages a batch writes, by sub-folder of the output tree (the
    reports mirror it): corrected now, or skipped as current with their outputs."""
    done: dict[Path, list[Path]] = {}
    for j, o in zip(jobs, outcomes):
        if o.status == "ok" or (o.status == "skipped" and o.outputs):
            done.setdefault(j.output.parent.relative_to(out), []).append(j.input)
    return done


def correct_paths(inputs: Sequence[str | Path], settings, *, out: str | Path, fmt: str = "csv",
                  force: bool = False, workers: int = 1, scheduler: str | None = None,
                  glob: Sequence[str] | None = None, report: str | Path | None = None,
                  staging=None, words: Callable[[str], str] = str,
                  on_plan: Callable[[list[Job]], None] | None = None,
                  on_start: Callable[[int], None] | None = None,
                  on_progress: Callable[[Outcome], None] | None = None) -> Outcomes:
    """Correct every session of folders and files into ``out``, as ``isocorrect apply`` does.

    Parameters
    ----------
    inputs : sequence of path
        Files and folders (local paths; URLs through ``staging``).
    settings : ApplySettings
    out : path
        The output folder: ``<out>/<sub/folders>/<stem>_corrected.<fmt>`` and
        ``<stem>_corrected_reps.csv``, each with its provenance.
    fmt : {"csv", "parquet"}
    force : bool
        Redo files whose outputs are current.
    workers : int
        Worker processes (or Dask workers with ``scheduler="local"``).
    scheduler : str, optional
        ``"local"`` or a Dask scheduler address.
    glob : sequence of str, optional
        File-name patterns for folders.
    report : path, optional
        Also write each corrected session's report page (``NAME_report.html``) here,
        mirroring the output tree.
    staging : isocorrect.io.remote.Staging, optional
        Local copies of remote inputs and outputs: earlier outputs are fetched for the
        resume rule, each file's outputs uploaded when it is done.
    words : callable
        Rewords the warnings and notes of the report pages (the command line names its
        options there).
    on_plan : callable, optional
        Called with the jobs once they are planned.
    on_start : callable, optional
        Called with the number of files to correct, before the first starts.
    on_progress : callable, optional
        Called with each file's :class:`Outcome` when it is done (after its upload).

    Returns
    -------
    Outcomes
        One :class:`Outcome` per job, in order; ``.reports`` the pages written.

    Raises
    ------
    UsageError, InputError
        Bad inputs or output folder, before any file is corrected. A file that fails
        is an outcome, never an exception.
    """
    fmt = (fmt or "csv").lower()
    if report is not None:
        check_output_folder(report)  # refused before any file is corrected
    jobs = plan_paths(inputs, out, glob=glob, fmt=fmt,
                      include_personal=settings.include_personal, staging=staging)
    if on_plan is not None:
        on_plan(jobs)
    out = make_output_folder(out)
    if staging is not None and not force:  # earlier remote outputs, for the resume rule
        staging.fetch_outputs(o for j in jobs if not j.skip for o in j.outputs)

    def done(o: Outcome) -> None:
        if staging is not None and o.status == "ok":
            try:
                staging.upload(o.outputs)
            except InputError as exc:
                o.status, o.reason = "failed", f"cannot write its output: {exc}"
        if on_progress is not None:
            on_progress(o)

    outcomes = run_batch(jobs, settings, workers=workers, force=force, fmt=fmt,
                         on_start=on_start, on_done=done, scheduler=scheduler)
    reports: list[Path] = []
    finished = len(outcomes) == len(jobs) and not any(o.status == "interrupted"
                                                      for o in outcomes)
    if report is not None and finished:
        for rel, files in report_groups(jobs, outcomes, out).items():
            reports.extend(write_reports(files, settings, Path(report) / rel, words=words))
    return Outcomes(outcomes, reports)


__all__ = ["correct_paths", "plan_paths", "report_groups", "Outcomes"]
