"""Running a batch: correct every session of a clinic folder, in parallel, resumably.

- :func:`discover` walks a folder (recursively) for readable files, optionally
  filtered by glob patterns, skipping the output folder and hidden files;
- :func:`plan` mirrors the input tree under the output folder
  (``<out>/<sub/folders>/<stem>_corrected.csv`` and ``<stem>_corrected_reps.csv``);
- :func:`run_batch` runs :func:`run_one` on N worker processes
  (:class:`concurrent.futures.ProcessPoolExecutor`; on Linux the workers are
  forked from a parent that has already imported the correction code, so they
  start without importing anything); a file is skipped unless ``force`` when
  its outputs are newer than it and their provenance records the same input
  (SHA-256), the same settings (:meth:`ApplySettings.fingerprint`) and the
  same tool version, so an interrupted batch resumes where it stopped and a
  batch run again with other parameters redoes every file, saying why
  (:func:`stale_reason`; the outputs' checksums are verified too); each
  file's failure is caught in its worker and reported as one line; files a
  scan leaves out (hidden, ``*_corrected*``, ``.CTA``, not regular) are
  reported as skipped with their reason. The output folder is locked, workers
  die with their parent and Ctrl-C stops scheduling at once
  (:mod:`isocorrect.batch.safety`; docs/guarantees.md).
"""

from __future__ import annotations

import fnmatch
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from isocorrect.batch.jobs import Job, Outcome, shown_label
from isocorrect.batch.safety import (FolderLock, parent_gone, remove_stale_temporaries,
                                    skip_reason, worker_init)
from isocorrect.batch.cluster import run_on_dask
from isocorrect.batch.resume import stale_reason, up_to_date
from isocorrect.correct.pipeline import (MAPPED_EXTENSIONS, READABLE_EXTENSIONS, correct_file,
                                         readable_by_default)
from isocorrect.errors import IsocorrectError, UsageError
from isocorrect.io.atomic import is_own_temporary, os_reason
from isocorrect.io.inputs import check_regular
from isocorrect.io.privacy import public_file_name, scrub
from isocorrect.io.write import check_output_path, file_sha256, write_result

#: Default extensions picked up by a folder scan (case-insensitive); a ``.c3d`` file too when
#: its channel map lies beside it (:func:`~isocorrect.correct.pipeline.readable_by_default`).
DEFAULT_EXTENSIONS = READABLE_EXTENSIONS
OUTPUT_SUFFIX = "_corrected"


def _matches(name: str, patterns: Sequence[str] | None) -> bool:
    if patterns:
        return any(fnmatch.fnmatch(name, p) or fnmatch.fnmatch(name.lower(), p.lower())
                   for p in patterns)
    return Path(name).suffix.lower() in DEFAULT_EXTENSIONS


def discover(root: Path, patterns: Sequence[str] | None = None,
             exclude: Iterable[Path] = ()) -> list[Path]:
    """Readable files under ``root`` (sorted), recursing into sub-folders.

    Parameters
    ----------
    root : Path
        A folder.
    patterns : sequence of str, optional
        Glob patterns on the file name (``*.CTM``); default: the readable
        extensions (:data:`DEFAULT_EXTENSIONS`).
    exclude : iterable of Path
        Folders not to enter (the output folder, when it lies inside ``root``).

    Returns
    -------
    list of Path
        Hidden files and folders, isocorrect's own outputs (``*_corrected*``),
        ``.CTA`` practice trials and anything that is not a regular file (a FIFO
        named ``*.csv``) are left out; those files are listed with their reason in
        the returned list's ``skipped`` (:func:`plan` turns them into skipped jobs).
    """
    root = Path(root)
    skip = {Path(p).resolve() for p in exclude}
    found = Found()
    for dirpath, dirnames, filenames in os.walk(root):
        here = Path(dirpath)
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".")
                             and (here / d).resolve() not in skip)
        for f in sorted(filenames):
            p = here / f
            if not patterns and Path(f).suffix.lower() in MAPPED_EXTENSIONS \
                    and not readable_by_default(p):
                found.skipped.append((p, "C3D file without a channel map beside it "
                                          "(NAME.c3d.toml or c3d-map.toml): not read"))
                continue
            if not (_matches(f, patterns) or (not patterns and (readable_by_default(p)
                                                                 or f.lower().endswith(".cta")))):
                continue
            why = skip_reason(p, OUTPUT_SUFFIX)
            if why is None:
                found.append(p)
            elif not is_own_temporary(f):
                found.skipped.append((p, why))
    return found


class Found(list):
    """The files :func:`discover` found; ``skipped`` holds (path, reason) for the files it
    left out: hidden, isocorrect's own outputs, ``.CTA`` practice trials, not regular."""

    def __init__(self, *args):
        super().__init__(*args)
        self.skipped: list[tuple[Path, str]] = []


def check_out_folder(inputs: Sequence[Path], out_dir: Path) -> None:
    """Refuse an output folder that is one of the input folders.

    The outputs would land beside the clinic's files. An output folder inside
    an input tree (a sub-folder) is fine: :func:`discover` does not enter it.

    Parameters
    ----------
    inputs : sequence of Path
        Folders, or files (their folder counts).
    out_dir : Path

    Raises
    ------
    UsageError
        ``out_dir`` is an input folder.
    """
    out_r = Path(out_dir).resolve()
    for p in inputs:
        p = Path(p)
        folder = p if os.path.isdir(p) else p.parent
        if folder.resolve() == out_r:
            raise UsageError(f"`out_dir` {out_dir} is an input folder ({p}): the outputs would be "
                             "written among the inputs; choose another folder (a sub-folder "
                             "is fine)")


def plan(inputs: Sequence[Path], out_dir: Path, *, root: Path | None = None,
         fmt: str = "csv", include_personal: bool = False) -> list[Job]:
    """Output paths mirroring the input tree.

    An output is named after its input's public name (:mod:`isocorrect.io.privacy`):
    ``Doe 10_59_09 AM 60 5 Left 1.csv`` → ``10_59_09 AM 60 5 Left 1_corrected.csv``.
    When two inputs of one folder have the same public name (two subjects
    exported at the same second), each such output gets the first 8 hex digits
    of its input's SHA-256 (unrelated to the name), and so does its label in
    the summary (``10_59_09 AM 60 5 Left 1.csv [4114980c]``), so that every row
    can be matched to its output. The tag appears only while the clash exists:
    adding or removing a same-named file renames these outputs.

    Parameters
    ----------
    inputs : sequence of Path
        Files (from :func:`discover`, or given one by one).
    out_dir : Path
        Output folder.
    root : Path, optional
        The folder the inputs were found in (its tree is mirrored); without
        it, outputs go straight into ``out_dir``.
    fmt : {"csv", "parquet"}
    include_personal : bool
        Name outputs after the inputs' full names.

    Raises
    ------
    UsageError
        Two inputs would write the same output.
    """
    ext = ".parquet" if fmt == "parquet" else ".csv"
    rels = [Path(p).relative_to(root) if root is not None else Path(Path(p).name) for p in inputs]

    def stem(rel: Path) -> str:
        return rel.stem if include_personal else Path(public_file_name(rel.name)).stem

    groups: dict[Path, list[int]] = {}
    for k, rel in enumerate(rels):
        groups.setdefault(rel.parent / stem(rel), []).append(k)
    # each input of a clash, hashed once (an unreadable file fails later on its own line)
    hashes = {j: _tag(inputs[j]) for clash in groups.values() if len(clash) > 1 for j in clash}
    jobs: list[Job] = []
    seen: dict[Path, Path] = {}
    for k, (p, rel) in enumerate(zip(inputs, rels)):
        p = Path(p)
        base = stem(rel)
        clash = groups[rel.parent / base]
        tag = ""
        if len(clash) > 1 and len({rels[j].name for j in clash}) == len(clash):
            tag = hashes[k]
            # byte-identical copies: numbered in the (sorted) order they were found
            same = [j for j in clash[:clash.index(k)] if hashes[j] == tag]
            if same:
                tag = f"{tag}_{len(same) + 1}"
            base = f"{base}_{tag}"
        out = Path(out_dir) / rel.parent / f"{base}{OUTPUT_SUFFIX}{ext}"
        if out in seen:
            raise UsageError(f"{shown_label(str(seen[out]), include_personal)} and "
                             f"{shown_label(str(p), include_personal)} would both write "
                             f"{out}; give them different names or separate `out_dir` folders")
        seen[out] = p
        jobs.append(Job(p, out, str(rel), tag))
    for p, why in getattr(inputs, "skipped", ()):
        rel = Path(p).relative_to(root) if root is not None else Path(Path(p).name)
        jobs.append(Job(Path(p), Path(out_dir) / rel.parent / f"{rel.name}.skipped", str(rel),
                        skip=why))
    return jobs


def _tag(path) -> str:
    try:
        if not Path(path).is_file():  # a FIFO is never opened
            return "notafile"
        return file_sha256(path)[:8]
    except OSError:
        return "unreadable"


def run_one(job: Job, settings, fmt: str | None = None, why: str = "") -> Outcome:
    """Correct one file and write its outputs; never raises for a bad file.

    ``why`` (from :func:`stale_reason`) is said in the outcome when earlier
    outputs are replaced.
    """
    t0 = time.perf_counter()
    label = job.shown(getattr(settings, "include_personal", False))
    if parent_gone():  # the batch was killed: write nothing more
        os._exit(1)
    try:
        check_regular(job.input)  # a FIFO or device is never opened
        job.output.parent.mkdir(parents=True, exist_ok=True)
        check_output_path(job.output, [job.input])
        res = correct_file(job.input, settings)
        written = write_result(res, job.output, fmt)
        reps = res.rep_columns
        n_mov = int(len(reps["movement"]))
        info = {"movements": n_mov}
        if n_mov:
            info["max_peak_raw_nm"] = float(reps["peak_torque_raw_nm"].max())
            info["max_peak_nm"] = float(reps["peak_torque_nm"].max())
        warnings = list(res.summary["warnings"])
        info["warnings"] = warnings
        n_w = len(warnings)
        reason = ((f"redone, {why}: " if why else "")
                  + f"{n_mov} movement{'' if n_mov == 1 else 's'}"
                  + (f", {n_w} warning(s)" if n_w else ""))
        return Outcome(label, "ok", reason, [str(w) for w in written],
                       time.perf_counter() - t0, info)
    except IsocorrectError as exc:
        return Outcome(label, "failed", _public_text(str(exc), job, settings),
                       seconds=time.perf_counter() - t0)
    except MemoryError:
        return Outcome(label, "failed", "out of memory", seconds=time.perf_counter() - t0)
    except OSError as exc:
        return Outcome(label, "failed", _public_text(f"cannot write its output: "
                                                     f"{os_reason(exc)}", job, settings),
                       seconds=time.perf_counter() - t0)
    except Exception as exc:  # a bug or an OS error: isolate it to this file
        msg = str(exc).splitlines()[0] if str(exc) else ""
        return Outcome(label, "failed", _public_text(f"{type(exc).__name__}: {msg}", job,
                                                     settings),
                       seconds=time.perf_counter() - t0)


def _public_text(text: str, job: Job, settings) -> str:
    """``text`` with the input's file name replaced by its public form."""
    if getattr(settings, "include_personal", False):
        return text
    return scrub(text, [job.input])


def _context():
    import multiprocessing as mp

    if sys.platform.startswith("linux"):
        return mp.get_context("fork")
    return mp.get_context()


#: The reason given for the files a Ctrl-C left undone.
INTERRUPTED = ("not done: the batch was interrupted (Ctrl-C); no output of it was written "
               "(run the same command again to finish)")


def run_batch(jobs: Sequence[Job], settings, *, workers: int = 1, force: bool = False,
              fmt: str | None = None,
              on_start: Callable[[int], None] | None = None,
              on_done: Callable[[Outcome], None] | None = None,
              out_dir: Path | None = None, scheduler: str | None = None) -> list[Outcome]:
    """Correct every job; return the outcomes in the jobs' order.

    The output folder is locked for the whole batch (:class:`~isocorrect.batch.safety.FolderLock`)
    and cleared of the temporaries an interrupted earlier write of these outputs left.
    Workers die with this process. Ctrl-C stops scheduling at once: files already
    running finish (a second Ctrl-C abandons them; nothing partial is left), the rest
    are reported ``interrupted`` (:func:`exit_code` gives 130).

    Parameters
    ----------
    jobs : sequence of Job
    settings : ApplySettings
    workers : int
        Processes (1: in this process).
    force : bool
        Redo files whose outputs are current (see :func:`stale_reason`).
    fmt : str, optional
        Output format.
    on_start : callable, optional
        Called once with the number of files to run (after the workers started).
    on_done : callable, optional
        Called with each :class:`Outcome` as it finishes (progress display).
    out_dir : Path, optional
        The folder to lock (default: the folder all outputs lie under).
    scheduler : str, optional
        Run the files on a Dask cluster instead of local processes: ``local`` (a
        ``LocalCluster`` of ``workers`` processes) or ``tcp://HOST:PORT``
        (:mod:`isocorrect.batch.cluster`). The same resume rule, lock and outcomes.

    Raises
    ------
    UsageError
        ``workers`` below 1.
    InputError
        Another live batch holds the output folder's lock.
    """
    if workers < 1:
        raise UsageError(f"`workers` {workers}: give at least 1", param="workers", value=workers)
    folder = Path(out_dir) if out_dir is not None else _out_root(jobs)
    folder.mkdir(parents=True, exist_ok=True)
    with FolderLock(folder):
        remove_stale_temporaries((o for j in jobs if not j.skip for o in j.outputs),
                                 folders=[folder])
        results: list[Outcome | None] = [None] * len(jobs)
        todo, why = _triage(jobs, settings, force, results)
        for r in results:
            if r is not None and on_done:
                on_done(r)
        try:
            if scheduler is not None and todo:
                _run_dask(jobs, todo, why, settings, fmt, results, workers, scheduler,
                          on_start, on_done)
            elif workers == 1 or len(todo) <= 1:
                _run_here(jobs, todo, why, settings, fmt, results, on_start, on_done)
            else:
                _run_pool(jobs, todo, why, settings, fmt, results, workers, on_start, on_done)
        except KeyboardInterrupt:
            personal = getattr(settings, "include_personal", False)
            for i in todo:
                if results[i] is None:
                    results[i] = Outcome(jobs[i].shown(personal), "interrupted", INTERRUPTED)
    return [r for r in results if r is not None]


def _out_root(jobs: Sequence[Job]) -> Path:
    """The folder every job's output lies under."""
    if not jobs:
        return Path(".")
    return Path(os.path.commonpath([str(j.output.parent.absolute()) for j in jobs]))


def _triage(jobs, settings, force, results) -> tuple[list[int], dict[int, str]]:
    """Fill ``results`` for the jobs not to run (skipped, current); the others' indices and
    why each is (re)done. A job whose paths cannot even be looked at fails on its own."""
    todo: list[int] = []
    why: dict[int, str] = {}
    personal = getattr(settings, "include_personal", False)
    for i, job in enumerate(jobs):
        if job.skip:
            results[i] = Outcome(job.shown(personal), "skipped", job.skip)
            continue
        try:
            check_regular(job.input)  # never hashed nor opened when it is a FIFO or device
            reason = "" if force else stale_reason(job, settings)
        except IsocorrectError as exc:
            results[i] = Outcome(job.shown(personal), "failed",
                                 _public_text(str(exc), job, settings))
            continue
        except OSError as exc:  # e.g. an output name too long for the file system
            results[i] = Outcome(job.shown(personal), "failed",
                                 _public_text(f"cannot write its output: {os_reason(exc)}",
                                              job, settings))
            continue
        if reason is None:
            results[i] = Outcome(job.shown(personal), "skipped",
                                 "outputs current: same input, settings and version, "
                                 "checksums verified (`force` redoes)",
                                 [str(o) for o in job.outputs])
        else:
            why[i] = reason
            todo.append(i)
    return todo, why


def _run_here(jobs, todo, why, settings, fmt, results, on_start, on_done) -> None:
    if on_start:
        on_start(len(todo))
    for i in todo:
        results[i] = run_one(jobs[i], settings, fmt, why[i])
        if on_done:
            on_done(results[i])


def _run_dask(jobs, todo, why, settings, fmt, results, workers, scheduler, on_start,
              on_done) -> None:
    """Run ``todo`` on a Dask cluster (:func:`isocorrect.batch.cluster.run_on_dask`)."""
    personal = getattr(settings, "include_personal", False)

    def failed(job, exc) -> Outcome:
        return Outcome(job.shown(personal), "failed", f"worker failed: {type(exc).__name__}")

    if on_start:
        on_start(len(todo))
    done = run_on_dask(run_one, jobs, settings, fmt, why, todo, scheduler=scheduler,
                       workers=workers, on_done=on_done, failed=failed)
    for i, outcome in done.items():
        results[i] = outcome


def _run_pool(jobs, todo, why, settings, fmt, results, workers, on_start, on_done) -> None:
    """Run ``todo`` on worker processes that die with this one; Ctrl-C: see :func:`run_batch`."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    personal = getattr(settings, "include_personal", False)
    ex = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=_context(),
                             initializer=worker_init, initargs=(os.getpid(),))

    def collect(fut, futures) -> None:
        i = futures[fut]
        try:
            results[i] = fut.result()
        except Exception as exc:  # a worker died (killed, out of memory)
            results[i] = Outcome(jobs[i].shown(personal), "failed",
                                 f"worker failed: {type(exc).__name__}")
        if on_done:
            on_done(results[i])

    futures: dict = {}
    try:
        # submit before any display thread starts: the workers fork at the first submit
        futures = {ex.submit(run_one, jobs[i], settings, fmt, why[i]): i for i in todo}
        if on_start:
            on_start(len(todo))
        for fut in as_completed(futures):
            collect(fut, futures)
    except KeyboardInterrupt:
        for f in futures:
            f.cancel()  # stop scheduling: only the files already handed to a worker go on
        try:
            for fut in as_completed([f for f in futures if not f.cancelled()]):
                collect(fut, futures)
        except KeyboardInterrupt:  # a second Ctrl-C: abandon them (they remove their temporaries)
            _terminate_workers(ex)
        raise
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


def _terminate_workers(ex) -> None:
    for proc in list(getattr(ex, "_processes", {}).values()):
        try:
            proc.terminate()
        except (OSError, AttributeError):
            pass


def exit_code(outcomes: Sequence[Outcome]) -> int:
    """130 when the batch was interrupted (Ctrl-C), else 1 when some file failed, else 0."""
    if any(o.status == "interrupted" for o in outcomes):
        return 130
    return 1 if any(o.status == "failed" for o in outcomes) else 0


__all__ = ["Job", "Outcome", "discover", "check_out_folder", "plan", "up_to_date", "stale_reason",
           "shown_label", "run_one", "run_batch", "exit_code", "DEFAULT_EXTENSIONS"]
