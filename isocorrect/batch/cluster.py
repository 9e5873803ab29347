"""Batches on a Dask cluster: the same jobs, resume rule, isolated failures and summary as the
local pool, with the files spread over a cluster's workers (``pip install 'isocorrect[dask]'``).

``scheduler`` is ``"local"`` (a :class:`distributed.LocalCluster` on this machine) or the
address of a running scheduler (``tcp://HOST:PORT``). Every worker must see the input and output
folders at the same paths (a shared file system); URL inputs and outputs reach the workers as the
local staging copies of :mod:`isocorrect.io.remote`. See docs/commands/apply.md.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from isocorrect.errors import UsageError

#: Workers of a ``local`` cluster (processes, one thread each: the correction is numpy-bound).
LOCAL_WORKERS = 2


def _distributed():
    try:
        import distributed
    except ImportError:
        raise UsageError("`scheduler` needs Dask: pip install 'isocorrect[dask]'") from None
    return distributed


def connect(scheduler: str, workers: int = LOCAL_WORKERS):
    """A :class:`distributed.Client` for ``scheduler`` (``local`` or ``tcp://HOST:PORT``).

    Raises
    ------
    UsageError
        Dask is not installed, the address is not a scheduler address, or nothing answers there.
    """
    distributed = _distributed()
    if scheduler == "local":
        cluster = distributed.LocalCluster(n_workers=max(1, workers), threads_per_worker=1,
                                           processes=True, dashboard_address=None)
        return distributed.Client(cluster)
    if "://" not in scheduler:
        raise UsageError(f"`scheduler` {scheduler}: give 'local' or an address such as "
                         "tcp://HOST:8786")
    try:
        return distributed.Client(scheduler, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"`scheduler` {scheduler}: no Dask scheduler answers there "
                         f"({type(exc).__name__})") from None


def run_on_dask(run_one: Callable, jobs: Sequence, settings, fmt, why: dict[int, str],
                todo: Sequence[int], *, scheduler: str, workers: int = LOCAL_WORKERS,
                on_done: Callable | None = None, failed: Callable | None = None) -> dict:
    """Run ``run_one(job, settings, fmt, why)`` for the ``todo`` jobs on a cluster.

    Parameters
    ----------
    run_one : callable
        The per-file function of the local pool (it never raises for a bad file).
    jobs, settings, fmt, why, todo
        As the local pool has them: all jobs, the settings, the output format, the reason
        each job is redone, and the indices of the jobs to run.
    scheduler : str
        ``local`` or ``tcp://HOST:PORT``.
    on_done : callable, optional
        Called with each outcome as it finishes.
    failed : callable, optional
        ``failed(job, exc)`` → the outcome of a job whose worker died.

    Returns
    -------
    dict
        Job index → outcome.
    """
    distributed = _distributed()
    client = connect(scheduler, workers)
    out = {}
    try:
        futures = {client.submit(run_one, jobs[i], settings, fmt, why.get(i, ""), pure=False,
                                 key=f"isocorrect-{i}-{jobs[i].output.name}"): i for i in todo}
        for fut in distributed.as_completed(futures):
            i = futures[fut]
            try:
                out[i] = fut.result()
            except Exception as exc:  # the worker died (killed, out of memory)
                if failed is None:
                    raise
                out[i] = failed(jobs[i], exc)
            if on_done:
                on_done(out[i])
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None and scheduler == "local":
            cluster.close()
    return out
