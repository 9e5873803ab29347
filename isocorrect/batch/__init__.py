"""Batches: correct every session of a clinic folder, in parallel, resumably.

- :mod:`.jobs`: :class:`Job` (a file and its outputs) and :class:`Outcome` (what happened);
- :mod:`.runner`: :func:`discover` (the folder scan), :func:`plan` (the output tree),
  :func:`run_batch` on worker processes and :func:`run_one`, :func:`exit_code`;
- :mod:`.resume`: whether a file's earlier outputs are current (:func:`stale_reason`);
- :mod:`.safety`: the output folder's lock, stale temporaries, workers that die with their
  parent;
- :mod:`.cluster`: the same jobs on a Dask cluster.

The guarantees: docs/guarantees.md.
"""

from __future__ import annotations

from isocorrect.batch.jobs import Job, Outcome, shown_label
from isocorrect.batch.runner import (DEFAULT_EXTENSIONS, OUTPUT_SUFFIX, Found, check_out_folder,
                                     discover, exit_code, plan, run_batch, run_one)

__all__ = ["Job", "Outcome", "shown_label", "discover", "plan", "run_batch", "run_one",
           "exit_code", "check_out_folder", "Found", "DEFAULT_EXTENSIONS", "OUTPUT_SUFFIX"]
