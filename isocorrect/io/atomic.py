"""Where an output may go, and writing it there atomically.

An output replaces only a regular file (or goes to stdout with ``-``). A
character device named on purpose (``/dev/null``, ``/dev/stdout``,
``/dev/stderr``, ``/dev/fd/N``) is written in place, never renamed over; any
other device, a FIFO, a socket or a folder (or a symbolic link to one) is
refused. Everything else is written to a hidden temporary file in the target
folder (``.<name>.<random>.tmp``) and renamed over the target, so an
interrupted write never leaves a partial file under the final name. A write
that fails (disk full, file-size limit) removes the temporary and names the
file. See docs/guarantees.md.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

from isocorrect.errors import InputError, UsageError

#: Character devices a user names on purpose: written to in place.
IN_PLACE_DEVICES = ("/dev/null", "/dev/stdout", "/dev/stderr")

#: How the temporary files of :func:`atomic_write` are named (prefix ``.<name>.``).
TMP_SUFFIX = ".tmp"

#: Prefix of the empty files :func:`writable_folder` makes and removes at once.
PROBE_PREFIX = ".isocorrect-probe."

_KIND = {stat.S_IFIFO: "a named pipe (FIFO)", stat.S_IFSOCK: "a socket",
         stat.S_IFCHR: "a character device", stat.S_IFBLK: "a block device",
         stat.S_IFDIR: "a folder"}

_ERRNO_TEXT = {errno.ELOOP: "too many levels of symbolic links (a link loop?)",
               errno.ENAMETOOLONG: "the file name is too long",
               errno.ENOTDIR: "a part of the path is not a folder",
               errno.EACCES: "permission denied",
               errno.EPERM: "operation not permitted",
               errno.ENOSPC: "no space left on the device",
               errno.EFBIG: "the file is larger than allowed (file-size limit)",
               errno.EDQUOT: "disk quota exceeded",
               errno.EROFS: "read-only file system",
               errno.EIO: "input/output error"}


def os_reason(exc: OSError) -> str:
    """A short reason for an OS error, in words (no errno number, no file name)."""
    return _ERRNO_TEXT.get(exc.errno, (exc.strerror or str(exc)).lower())


def node_kind(mode: int) -> str:
    """``"a named pipe (FIFO)"``, ``"a socket"``... for a ``st_mode`` that is not a regular file."""
    return _KIND.get(stat.S_IFMT(mode), "not a regular file")


def stat_or_fail(path: str | Path, missing: str, failed: str) -> os.stat_result:
    """``os.stat(path)``, or an :class:`InputError` naming ``path``: ``missing`` when it does
    not exist, ``"<failed>: <reason>"`` for any other OS error (a loop, a name too long...)."""
    try:
        return os.stat(path)
    except FileNotFoundError:
        raise InputError(missing, path=path) from None
    except OSError as exc:
        raise InputError(f"{failed}: {os_reason(exc)}", path=path) from None


def in_place_device(path: str | Path) -> bool:
    """True when ``path`` names a device the user means to write through (``/dev/null``...).

    Decided on the name as given (``/dev/stdout`` is a link to whatever stdout is), so it
    is written in place and never renamed over.
    """
    s = os.path.normpath(os.path.abspath(str(path)))
    if s in IN_PLACE_DEVICES:
        return True
    head, _, tail = s.rpartition("/")
    return head in ("/dev/fd", "/proc/self/fd") and tail.isdigit()


def output_target(out: str | Path) -> Path:
    """The file an output to ``out`` replaces: ``out`` itself, or the regular file a symbolic
    link points to (the link is kept).

    Raises
    ------
    UsageError
        ``out`` is (or links to) a folder, a FIFO, a socket or a device not named on
        purpose (exit code 2).
    InputError
        The path cannot be looked at (link loop, name too long, permission).
    """
    out = Path(out)
    if str(out) == "-" or in_place_device(out):
        return out
    if str(out).endswith(("/", os.sep)):
        raise UsageError("the output names a folder (ends with '/'); give a file name",
                         path=out)
    try:
        st = os.stat(out)
    except FileNotFoundError:
        return _dangling(out)
    except OSError as exc:
        raise InputError(f"cannot write here: {os_reason(exc)}", path=out) from None
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"the output is {node_kind(st.st_mode)}; outputs replace regular "
                         "files only (or '-' for stdout, /dev/null to discard)", path=out)
    return Path(os.path.realpath(out)) if out.is_symlink() else out


def _dangling(out: Path) -> Path:
    """``out`` does not exist: fine unless it is a link pointing nowhere (or in a loop)."""
    try:
        os.lstat(out)
    except FileNotFoundError:
        return out
    except OSError as exc:
        raise InputError(f"cannot write here: {os_reason(exc)}", path=out) from None
    raise UsageError("the output is a symbolic link to nothing; remove it or name a file",
                     path=out)


def check_output_path(out: str | Path, inputs=()) -> Path:
    """Refuse an output that is one of the inputs, not a regular file, or in a folder that
    cannot be written.

    Parameters
    ----------
    out : str or Path
    inputs : sequence of path
        The command's inputs (an output never replaces one).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    UsageError
        Output equal to an input, or a folder/FIFO/socket/device (exit code 2).
    InputError
        Folder missing or not writable, or the path cannot be looked at (exit code 1).
    """
    out = Path(out)
    if str(out) == "-" or in_place_device(out):
        return out
    target = output_target(out)
    for i in inputs:
        try:
            if Path(i).resolve() == target.resolve():
                raise UsageError("output path is the input file; choose another name",
                                 path=out)
        except OSError:
            pass
    folder = target.parent if str(target.parent) else Path(".")
    st = stat_or_fail(folder, "output folder does not exist", "cannot write here")
    if not stat.S_ISDIR(st.st_mode):
        raise InputError("output folder is not a folder", path=folder)
    writable_folder(folder)
    return out


def writable_folder(folder: str | Path) -> None:
    """Refuse a folder no file can be made in, by making (and removing) a hidden temporary
    there: permissions, a read-only file system, ``/proc``, and the super-user alike.

    Raises
    ------
    InputError
        One line naming the folder and the reason.
    """
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError("output folder is not writable", path=folder)
    try:
        fd, tmp = tempfile.mkstemp(prefix=PROBE_PREFIX, suffix=TMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise InputError(f"output folder is not writable: {os_reason(exc)}",
                         path=folder) from None
    os.close(fd)
    with contextlib.suppress(FileNotFoundError):  # a batch's clean-up may have taken it
        os.unlink(tmp)


def check_output_folder(folder: str | Path) -> Path:
    """Refuse, before any work, a folder outputs cannot go into: one that exists and is not
    a folder (or is one that cannot be written), or whose nearest existing parent cannot
    hold it.

    Raises
    ------
    UsageError
        ``folder`` is a file or another non-folder node (exit code 2).
    InputError
        It cannot be looked at or written (exit code 1).
    """
    folder = Path(folder)
    probe = folder
    while True:
        try:
            st = os.stat(probe)
            break
        except FileNotFoundError:
            if probe.parent == probe:
                raise InputError("output folder does not exist", path=folder) from None
            probe = probe.parent if str(probe.parent) else Path(".")
        except OSError as exc:
            raise InputError(f"cannot write here: {os_reason(exc)}", path=folder) from None
    if not stat.S_ISDIR(st.st_mode):
        if probe == folder:
            kind = "a file" if stat.S_ISREG(st.st_mode) else node_kind(st.st_mode)
            raise UsageError(f"is {kind}, not a folder; outputs go into a folder here",
                             path=folder)
        raise InputError("cannot make this folder: a part of the path is not a folder",
                         path=folder)
    writable_folder(probe)
    return folder


def make_output_folder(folder: str | Path) -> Path:
    """``folder`` made (with its parents) where missing; refused in one line as
    :func:`check_output_folder` says where it cannot be."""
    folder = check_output_folder(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot make the output folder: {os_reason(exc)}",
                         path=folder) from None
    return folder


@contextlib.contextmanager
def all_or_none():
    """Outputs that belong together: paths appended to the yielded list are removed again
    when a later write fails, so no part of the set stays behind."""
    written: list[Path] = []
    try:
        yield written
    except BaseException:
        for p in written:
            with contextlib.suppress(OSError):
                Path(p).unlink()
        raise


@contextlib.contextmanager
def output_set(folder: str | Path):
    """A folder of outputs that belong together, made (with its parents) where missing.

    Paths appended to the yielded list are removed when a later step fails, and so are
    the folders this call made, once empty: a failed set leaves nothing behind, not even
    an empty folder.

    Raises
    ------
    InputError, UsageError
        As :func:`make_output_folder`.
    """
    folder = Path(folder)
    made = []
    probe = folder
    while not os.path.lexists(probe) and probe.parent != probe:
        made.append(probe)
        probe = probe.parent
    make_output_folder(folder)
    try:
        with all_or_none() as written:
            yield written
    except BaseException:
        for d in made:  # deepest first
            with contextlib.suppress(OSError):
                d.rmdir()
        raise


def atomic_write(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` then rename ``tmp_path`` over ``path``.

    The temporary file sits in the target folder (same file system), so the
    rename is atomic; on any error it is removed and the target is untouched.
    A device named on purpose (:func:`in_place_device`) is handed to ``writer``
    as it is.

    Raises
    ------
    UsageError
        ``path`` is not a regular file (see :func:`output_target`).
    InputError
        The write failed (disk full, file-size limit, permission): one line naming
        ``path``; nothing is left behind.
    """
    path = Path(path)
    if in_place_device(path):
        _guarded(writer, path, path)
        return path
    target = output_target(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=TMP_SUFFIX, dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write here: {os_reason(exc)}", path=path) from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        _guarded(writer, tmp_path, path)
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600; outputs follow the umask
        os.replace(tmp_path, target)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        raise InputError(f"cannot write: {os_reason(exc)}", path=path) from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def _guarded(writer: Callable[[Path], None], where: Path, shown: Path) -> None:
    """``writer(where)``; an OS error (also one pyarrow wraps) becomes one line naming ``shown``."""
    try:
        writer(where)
    except OSError as exc:
        raise InputError(f"cannot write: {os_reason(exc)}", path=shown) from None
    except Exception as exc:  # pyarrow reports a failed write as its own error type
        if not _is_io_failure(exc):
            raise
        raise InputError(f"cannot write: {_first_line(exc)}", path=shown) from None


def _is_io_failure(exc: Exception) -> bool:
    name = type(exc).__name__
    return name in ("ArrowIOError",) or "errno" in str(exc).lower() or isinstance(
        exc.__cause__ or exc.__context__, OSError)


def _first_line(exc: Exception) -> str:
    cause = exc.__cause__ or exc.__context__
    if isinstance(cause, OSError):
        return os_reason(cause)
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    for code, words in _ERRNO_TEXT.items():
        if f"errno {code}" in text.lower() or (os.strerror(code).lower() in text.lower()):
            return words
    return text


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def is_own_temporary(name: str) -> bool:
    """True for a file name :func:`atomic_write` makes (``.<name>.<random>.tmp``)."""
    return name.startswith(".") and name.endswith(TMP_SUFFIX) and name.count(".") >= 3


__all__ = ["check_output_path", "check_output_folder", "make_output_folder", "writable_folder",
           "output_set", "all_or_none", "atomic_write", "output_target", "in_place_device",
           "node_kind", "os_reason", "is_own_temporary", "IN_PLACE_DEVICES", "TMP_SUFFIX",
           "PROBE_PREFIX"]
