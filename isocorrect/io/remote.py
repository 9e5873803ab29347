"""Inputs and outputs named by fsspec URLs (``s3://bucket/clinic/``, ``memory://``, ``file://``).

Remote files pass through a local staging folder (:class:`Staging`, under ``TMPDIR``): an
input is copied there whole before anything reads it, so every reader, hash and check works
on a local file and the remote input is only ever read; an output is written there as any
output is (atomically, with its provenance sidecar) and then copied to its URL, data file
before sidecar, so a sidecar never describes a file that is not there yet. Earlier remote
outputs are copied back before a batch so that its resume rule holds for them too. fsspec is
an optional dependency (``pip install 'isocorrect[remote]'``). See docs/commands/apply.md.
"""

from __future__ import annotations

import os
import posixpath
import re
import secrets
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

from isocorrect.errors import InputError, IsocorrectError, UsageError
from isocorrect.io.atomic import TMP_SUFFIX
from isocorrect.io.write import SIDECAR_SUFFIX, sidecar_path

#: A URL: a scheme of two or more letters before ``://`` (``C:\\`` and ``C://`` are paths).
_URL = re.compile(r"^([A-Za-z][A-Za-z0-9+.\-]+)://")

#: Object stores: a put there is atomic (an object appears whole or not at all).
OBJECT_STORES = frozenset({"s3", "s3a", "gs", "gcs", "az", "abfs", "abfss", "adl", "oss"})

INSTALL = "pip install 'isocorrect[remote]'"


def is_url(text) -> bool:
    """True when ``text`` is an fsspec URL (``s3://...``), not a local path."""
    return bool(_URL.match(str(text)))


def shown_url(url: str) -> str:
    """``url`` as it may be printed: without credentials (``user:pass@``) or query
    (``?token=...``) and fragment."""
    url = str(url).split("?", 1)[0].split("#", 1)[0]
    m = _URL.match(url)
    if not m:
        return url
    rest = url[m.end():]
    host, sep, path = rest.partition("/")
    return f"{m.group(0)}{host.rpartition('@')[2]}{sep}{path}"


def open_url(url: str):
    """The file system and path of ``url``.

    Returns
    -------
    (fsspec.AbstractFileSystem, str)

    Raises
    ------
    UsageError
        fsspec, or the package of the URL's protocol, is not installed (exit code 2).
    InputError
        A protocol fsspec does not know, or a URL it cannot open: one line naming the
        URL (credentials left out).
    """
    try:
        import fsspec
    except ImportError:
        raise UsageError(f"URLs need fsspec: {INSTALL}", path=shown_url(url)) from None
    try:
        return fsspec.core.url_to_fs(url)
    except ImportError as exc:
        raise UsageError(f"this protocol's file system is not installed ({exc}); "
                         f"{INSTALL} and the protocol's package", path=shown_url(url)) from None
    except ValueError as exc:
        if "not known" in str(exc).lower():
            proto = _URL.match(url).group(1)
            raise InputError(f"unknown protocol {proto!r} (no fsspec file system of that name)",
                             path=shown_url(url)) from None
        raise InputError(f"cannot open: {exc}", path=shown_url(url)) from None


def _mtime(fs, path: str) -> float | None:
    """The remote file's modification time (POSIX seconds), None when the store has none."""
    try:
        t = fs.modified(path)
    except (NotImplementedError, AttributeError, OSError, KeyError, ValueError):
        return None
    return t.timestamp() if hasattr(t, "timestamp") else float(t)


def fetch(fs, path: str, local: Path) -> Path:
    """Copy the remote file ``path`` to ``local`` (with its modification time, when known).

    Raises
    ------
    FileNotFoundError, OSError
        As the file system raises them.
    """
    local.parent.mkdir(parents=True, exist_ok=True)
    fs.get_file(path, str(local))
    t = _mtime(fs, path)
    if t is not None:
        os.utime(local, (t, t))
    return local


def put(fs, local: Path, path: str) -> None:
    """Copy the finished local file ``local`` to ``path``, atomically.

    On an object store (:data:`OBJECT_STORES`) the put itself is atomic; elsewhere the file
    goes to a hidden temporary in the target folder (``.<name>.<random>.tmp``) that is then
    moved over the target (a rename on a local or network file system).
    """
    protocols = fs.protocol if isinstance(fs.protocol, (tuple, list)) else (fs.protocol,)
    if OBJECT_STORES.intersection(protocols):
        fs.put_file(str(local), path)
        return
    folder, name = posixpath.split(path)
    fs.makedirs(folder, exist_ok=True)
    tmp = posixpath.join(folder, f".{name}.{secrets.token_hex(4)}{TMP_SUFFIX}")
    try:
        fs.put_file(str(local), tmp)
        fs.mv(tmp, path)
    except BaseException:
        try:
            fs.rm(tmp)
        except Exception:  # the temporary may be gone already
            pass
        raise


def same_folder(a: str, b: str) -> bool:
    """True when URLs ``a`` and ``b`` name the same folder of one file system."""
    fa, pa = open_url(a)
    fb, pb = open_url(b)
    return type(fa) is type(fb) and pa.rstrip("/") == pb.rstrip("/")


class _Root:
    """A remote folder and its local mirror."""

    def __init__(self, url: str, fs, path: str, local: Path):
        self.url = url[:-1] if url.endswith("/") and not url.endswith("://") else url
        self.fs, self.path, self.local = fs, path.rstrip("/") or "/", local

    def remote(self, local: Path) -> str:
        rel = Path(local).relative_to(self.local).as_posix()
        return self.path if rel == "." else posixpath.join(self.path, rel)

    def shown(self, local: Path | None = None) -> str:
        base = shown_url(self.url)
        if local is None:
            return base
        rel = Path(local).relative_to(self.local).as_posix()
        return base if rel == "." else f"{base}/{rel}"


class Staging:
    """A local mirror of remote inputs and outputs, removed when the ``with`` block ends.

    ``input(url)`` and ``output(url)`` give the local paths to hand to the usual code;
    :meth:`fetch_outputs` copies earlier remote outputs back (resume); :meth:`upload` and
    :meth:`upload_new` copy written outputs to their URLs; :meth:`shown` turns any local
    staging path in a message into its URL (credentials left out).
    """

    def __init__(self):
        self.root = Path(tempfile.mkdtemp(prefix="isocorrect-remote-"))
        self.inputs: list[_Root] = []
        self.outputs: list[_Root] = []
        self._done: dict[Path, tuple[int, int]] = {}

    def __enter__(self) -> "Staging":
        return self

    def __exit__(self, *exc) -> None:
        shutil.rmtree(self.root, ignore_errors=True)

    # -- inputs -------------------------------------------------------------------------

    def input(self, url: str, exclude: Iterable[str] = ()) -> Path:
        """The local copy of a remote file, or the local mirror of a remote folder.

        A file is fetched at once. A folder is mirrored by empty placeholders (its hidden
        sub-folders and the ``exclude`` URLs left out) for the usual folder scan to choose
        from; :meth:`fetch_inputs` then fetches the files chosen.

        Raises
        ------
        InputError
            No such remote file or folder, or it cannot be read (one line naming the URL).
        """
        k = len(self.inputs)
        fs, path = open_url(url)
        try:
            is_dir = fs.isdir(path)
            if not is_dir:
                info = fs.info(path)
        except FileNotFoundError:
            raise InputError("no such file or folder", path=shown_url(url)) from None
        except Exception as exc:  # a back end's own error (permission, network)
            raise InputError(f"cannot read: {_reason(exc)}", path=shown_url(url)) from None
        name = posixpath.basename(path.rstrip("/")) or "root"
        if is_dir:
            root = _Root(url, fs, path, self.root / "in" / str(k) / name)
            self.inputs.append(root)
            self._mirror(root, [q.rstrip("/") for f, q in map(open_url, exclude)
                                if type(f) is type(fs)])
            return root.local
        root = _Root(_parent(url), fs, posixpath.dirname(path), self.root / "in" / str(k))
        self.inputs.append(root)
        local = root.local / name
        try:
            fetch(fs, path, local)
        except Exception as exc:  # a back end's own error (permission, network)
            raise InputError(f"cannot read: {_reason(exc)}", path=shown_url(url)) from None
        if info.get("type") not in (None, "file"):
            local.unlink()
            raise InputError(f"is {info.get('type')}, not a file: not read", path=shown_url(url))
        return local

    def _mirror(self, root: _Root, exclude: list[str]) -> None:
        """Empty placeholders for the files under ``root`` (not under ``exclude`` paths)."""
        root.local.mkdir(parents=True, exist_ok=True)
        try:
            found = root.fs.find(root.path, withdirs=False, detail=True)
        except Exception as exc:  # a back end's own error (permission, network)
            raise InputError(f"cannot list: {_reason(exc)}", path=root.shown()) from None
        for path, info in sorted(found.items()):
            rel = posixpath.relpath(path, root.path)
            parts = rel.split("/")
            if info.get("type", "file") != "file" or any(p.startswith(".") for p in parts[:-1]):
                continue
            if any(path.startswith(e + "/") for e in exclude):
                continue
            local = root.local.joinpath(*parts)
            local.parent.mkdir(parents=True, exist_ok=True)
            local.touch()

    def fetch_inputs(self, files: Iterable[Path]) -> None:
        """Fetch the chosen files of mirrored folders over their placeholders.

        A file that cannot be fetched loses its placeholder: it then fails on its own
        line (not found), as a local file that vanished does.
        """
        for f in files:
            root = self._root_of(f, self.inputs)
            if root is None:
                continue
            try:
                fetch(root.fs, root.remote(f), Path(f))
            except Exception:  # this file alone fails (not found), naming its URL
                Path(f).unlink(missing_ok=True)

    # -- outputs ------------------------------------------------------------------------

    def output(self, url: str, folder: bool) -> Path:
        """The local stand-in of a remote output folder (``folder``) or file.

        Raises
        ------
        UsageError
            A folder is wanted and the URL names a file.
        """
        k = len(self.outputs)
        fs, path = open_url(url)
        as_dir = folder or url.endswith("/") or _isdir(fs, path)
        if folder and _isfile(fs, path):
            raise UsageError(f"`out` {shown_url(url)} is a file; a batch needs a folder")
        local = self.root / "out" / str(k)
        if as_dir:
            self.outputs.append(_Root(url, fs, path, local))
            local.mkdir(parents=True, exist_ok=True)
            return local
        self.outputs.append(_Root(_parent(url), fs, posixpath.dirname(path), local))
        local.mkdir(parents=True, exist_ok=True)
        return local / posixpath.basename(path)

    def fetch_outputs(self, outputs: Iterable[Path]) -> None:
        """Copy back the earlier remote outputs (and sidecars) of these local outputs, so
        that a batch's resume rule judges them; an output without a sidecar is not fetched
        (it is redone)."""
        for o in outputs:
            root = self._root_of(o, self.outputs)
            if root is None:
                continue
            side = sidecar_path(o)
            try:
                fetch(root.fs, root.remote(side), side)
                fetch(root.fs, root.remote(o), Path(o))
            except Exception:  # none there, or unreadable: the file is redone
                continue
            self._done[Path(o)] = _stamp(o)
            self._done[side] = _stamp(side)

    def upload(self, outputs: Iterable[str | Path]) -> None:
        """Copy written local outputs to their URLs, each data file before its sidecar.

        Raises
        ------
        InputError
            A copy failed: one line naming the URL.
        """
        for o in outputs:
            o = Path(o)
            self._upload_one(o)
            if sidecar_path(o).exists():
                self._upload_one(sidecar_path(o))

    def upload_new(self) -> list[str]:
        """Upload every file of the output mirrors not uploaded (or fetched) as it is now:
        what a single-file run or the reports wrote. Returns their URLs as shown."""
        done = []
        for root in self.outputs:
            files = [p for p in sorted(root.local.rglob("*")) if p.is_file()
                     and not p.name.startswith(".")]
            files.sort(key=lambda p: p.name.endswith(SIDECAR_SUFFIX))  # data first
            for p in files:
                if self._done.get(p) != _stamp(p):
                    self._upload_one(p)
                    done.append(root.shown(p))
        return done

    def _upload_one(self, local: Path) -> None:
        root = self._root_of(local, self.outputs)
        if root is None or self._done.get(local) == _stamp(local):
            return
        try:
            put(root.fs, local, root.remote(local))
        except Exception as exc:  # a back end's own error (permission, network, quota)
            raise InputError(f"cannot write: {_reason(exc)}", path=root.shown(local)) from None
        self._done[local] = _stamp(local)

    # -- words --------------------------------------------------------------------------

    def shown(self, text) -> str:
        """``text`` with every local staging path replaced by its URL (no credentials)."""
        text = str(text)
        for root in sorted(self.inputs + self.outputs, key=lambda r: -len(str(r.local))):
            text = text.replace(str(root.local), root.shown())
        return text

    def reworded(self, exc: IsocorrectError) -> IsocorrectError:
        """The same error, naming URLs instead of staging paths."""
        return type(exc)(self.shown(exc.message), path=None if exc.path is None
                         else self.shown(exc.path), line=exc.line, column=exc.column,
                         param=exc.param, value=exc.value)

    def _root_of(self, local, roots: list[_Root]) -> _Root | None:
        local = Path(local)
        for r in roots:
            if local == r.local or r.local in local.parents:
                return r
        return None


def _parent(url: str) -> str:
    """The folder URL of a file URL (``s3://b/x/f.csv`` → ``s3://b/x``)."""
    head = _URL.match(url).group(0)
    rest = url[len(head):].split("?", 1)[0]
    return head + posixpath.dirname(rest)


def _stamp(p) -> tuple[int, int]:
    st = os.stat(p)
    return st.st_size, st.st_mtime_ns


def _isdir(fs, path: str) -> bool:
    try:
        return bool(fs.isdir(path))
    except (OSError, ValueError):
        return False


def _isfile(fs, path: str) -> bool:
    try:
        return bool(fs.isfile(path))
    except (OSError, ValueError):
        return False


def _reason(exc: Exception) -> str:
    """An error's words without any URL in them (which may carry credentials)."""
    if isinstance(exc, FileNotFoundError):
        return "not found"
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return re.sub(r"[A-Za-z][A-Za-z0-9+.\-]+://\S*", lambda m: shown_url(m.group(0)), text)


__all__ = ["is_url", "shown_url", "open_url", "fetch", "put", "same_folder", "Staging",
           "OBJECT_STORES"]
