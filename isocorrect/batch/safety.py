"""What keeps a batch safe: one batch per output folder, workers that die with their
parent, no temporaries left behind, and a reason for every file not corrected.

- :class:`FolderLock`: a lock file (``.isocorrect.lock``, holding the PID) taken with
  ``flock`` on the output folder; a lock left by a dead process is taken over, a live
  one refuses with one line;
- :func:`worker_init`: run in each worker process: it dies with its parent
  (``PR_SET_PDEATHSIG`` on Linux, and a parent-PID check before each file),
  leaves Ctrl-C to its parent and cleans up on SIGTERM;
- :func:`remove_stale_temporaries`: the hidden temporaries an interrupted write of
  these outputs left (``.<name>.<random>.tmp``);
- :func:`skip_reason`: why a file found in a folder is not corrected.

See docs/guarantees.md.
"""

from __future__ import annotations

import errno
import os
import signal
import socket
import stat
import sys
from pathlib import Path

from isocorrect.errors import InputError
from isocorrect.io.atomic import PROBE_PREFIX, TMP_SUFFIX, node_kind, os_reason

#: The lock file a batch holds in its output folder.
LOCK_NAME = ".isocorrect.lock"

#: What a batch says of isocorrect's own outputs and of hidden files it finds.
OWN_OUTPUT = "looks like an isocorrect output (its name holds '_corrected'): not corrected again"
HIDDEN = "hidden file (its name starts with '.'): not read"
PRACTICE = ("a CON-TREX practice trial (.CTA: a header without samples): nothing to correct")


class FolderLock:
    """An exclusive lock on an output folder, for as long as a batch writes into it.

    Parameters
    ----------
    folder : Path

    Raises
    ------
    InputError
        (on enter) Another live process holds the lock: one line with its PID.
    """

    def __init__(self, folder: Path):
        self.path = Path(folder) / LOCK_NAME
        self._fd: int | None = None

    def __enter__(self) -> "FolderLock":
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _read_holder(fd)
            os.close(fd)
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise InputError(f"cannot lock the output folder: {os_reason(exc)}",
                                 path=self.path.parent) from None
            raise InputError(f"another isocorrect batch{holder} is writing into this folder; "
                             "wait for it to finish or choose another `out_dir`",
                             path=self.path.parent) from None
        # ours now (a lock whose process died is released by the system: taken over)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        # the file stays (emptied): unlinking it would let a batch that opened it a moment
        # before lock a file nobody else sees, while a third creates and locks a new one
        if self._fd is not None:
            try:
                os.ftruncate(self._fd, 0)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None


def _read_holder(fd: int) -> str:
    """`` (PID 1234)`` from a lock file, '' if it does not say."""
    try:
        words = os.pread(fd, 200, 0).decode("ascii", "replace").split()
    except OSError:
        return ""
    return f" (PID {words[0]})" if words and words[0].isdigit() else ""


# -- workers ------------------------------------------------------------------------------

_PARENT = {"pid": None}


def worker_init(parent_pid: int) -> None:
    """Set up a worker process: it dies with ``parent_pid``, ignores Ctrl-C (the parent
    decides), and turns SIGTERM into a clean exit (temporaries removed)."""
    _PARENT["pid"] = parent_pid
    _die_with_parent()
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_term)


def _exit_on_term(signum, frame) -> None:
    raise SystemExit(128 + signum)


def _die_with_parent() -> None:
    """SIGKILL this process when its parent dies (Linux ``prctl``; elsewhere a no-op)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def parent_gone() -> bool:
    """True in a worker whose parent has died (it was re-parented)."""
    pid = _PARENT["pid"]
    return pid is not None and os.getppid() != pid


# -- temporaries ---------------------------------------------------------------------------

def remove_stale_temporaries(outputs, folders=()) -> int:
    """Remove the temporaries an interrupted write of ``outputs`` (or their sidecars) left.

    Only files named as :func:`isocorrect.io.atomic.atomic_write` names its own
    temporaries of exactly these outputs (``.<name>.<random>.tmp``) are removed, and the
    writability probes of :func:`isocorrect.io.atomic.writable_folder`
    (``.isocorrect-probe.<random>.tmp``) in their folders and in ``folders``; run while
    holding the folder's :class:`FolderLock`.

    Returns
    -------
    int
        How many were removed.
    """
    by_folder: dict[Path, set[str]] = {Path(f): set() for f in folders}
    for o in outputs:
        o = Path(o)
        by_folder.setdefault(o.parent, set()).update(
            {o.name, o.name + ".provenance.json"})
    removed = 0
    for folder, names in by_folder.items():
        try:
            entries = list(os.scandir(folder))
        except OSError:
            continue
        for e in entries:
            n = e.name
            if not (n.startswith(".") and n.endswith(TMP_SUFFIX)):
                continue
            base = n[1:-len(TMP_SUFFIX)].rsplit(".", 1)[0]
            if (base in names or n.startswith(PROBE_PREFIX)) and \
                    e.is_file(follow_symlinks=False):
                try:
                    os.unlink(e.path)
                    removed += 1
                except OSError:
                    pass
    return removed


# -- what a folder scan leaves out ------------------------------------------------------------

def skip_reason(path: Path, own_suffix: str) -> str | None:
    """Why ``path`` (found in a folder) is not corrected, or None when it is a candidate.

    Parameters
    ----------
    path : Path
    own_suffix : str
        The suffix isocorrect gives its outputs (``_corrected``).
    """
    name = path.name
    if name.startswith("."):
        return HIDDEN
    if path.suffix.lower() == ".cta":
        return PRACTICE
    if own_suffix in path.stem:
        return OWN_OUTPUT
    try:
        st = os.stat(path)
    except OSError as exc:
        return f"cannot be read: {os_reason(exc)}"
    if not stat.S_ISREG(st.st_mode):
        return f"{node_kind(st.st_mode)}, not a regular file: not read"
    return None


__all__ = ["FolderLock", "LOCK_NAME", "worker_init", "parent_gone",
           "remove_stale_temporaries", "skip_reason"]
