"""Safe file access: bounded reads of regular files, and atomic writes.

Private: :mod:`graspkit.cloud.io` re-exports :func:`atomic_write_bytes` and :func:`atomic_savez`.

Reading: :func:`open_regular` opens a path without blocking (a FIFO with no writer would
otherwise hang ``open``), then checks with ``fstat`` on the open descriptor, so the check and the
read are of the same file, that it is a regular file of at most :data:`MAX_FILE_BYTES`.  Character
devices (``/dev/zero``, ``/dev/urandom``), FIFOs, sockets and directories raise
:class:`~graspkit.errors.CloudFormatError` before one byte is read.

Writing: :func:`atomic_write` writes to ``.<target>.graspkit-<pid>-<random>.tmp`` beside the target,
fsyncs it and renames it onto the target.  On any exception, ``KeyboardInterrupt`` included, the
temporary file is removed.  A process killed with ``SIGKILL`` cannot clean up, so every write first
removes the graspkit temporary files of the same target whose process is gone, or that are older
than :data:`STALE_TMP_SECONDS`.

References
----------
DESIGN.md "Files" (atomic writes).
"""

from __future__ import annotations

import os
import re
import stat
import tempfile
import time
from pathlib import Path
from typing import IO, Any, Iterable

import numpy as np

from ..errors import CloudFormatError

__all__ = ["MAX_FILE_BYTES", "STALE_TMP_SECONDS", "open_regular", "read_regular", "atomic_write",
           "atomic_write_bytes", "atomic_savez", "stale_temp_files"]

#: Largest file a reader accepts (16 GiB): far above any sensor cloud, and a bound on the memory
#: a path can make a reader allocate.
MAX_FILE_BYTES = 16 << 30
#: A graspkit temporary file older than this (seconds) is stale even if its pid is alive again.
STALE_TMP_SECONDS = 3600.0

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISSOCK, "a socket"))


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------
def open_regular(path: str | os.PathLike, fname: str | None = None,
                 max_bytes: int | None = None) -> tuple[IO[bytes], int]:
    """Open ``path`` for binary reading if it is a regular file of bounded size.

    Parameters
    ----------
    path : str or path-like
        The file.
    fname : str, optional
        How error messages name it (default: the file name).
    max_bytes : int, optional
        Size limit in bytes (default :data:`MAX_FILE_BYTES`).

    Returns
    -------
    file, int
        The open binary file (the caller closes it) and its size in bytes.

    Raises
    ------
    CloudFormatError
        The path is a directory, a device, a FIFO or a socket, or the file is larger than the limit.
    FileNotFoundError, PermissionError
        As :func:`open`.
    """
    p = Path(path)
    fname = fname or p.name or str(p)
    limit = MAX_FILE_BYTES if max_bytes is None else int(max_bytes)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(p, flags)
    except IsADirectoryError:  # Windows and some file systems refuse to open directories
        raise CloudFormatError(f"{fname}: is a directory, not a point-cloud file") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = next((what for test, what in _KINDS if test(st.st_mode)), "not a regular file")
            raise CloudFormatError(f"{fname}: is {kind}, not a regular point-cloud file")
        if st.st_size > limit:
            raise CloudFormatError(f"{fname}: is {st.st_size} bytes, larger than the {limit}-byte limit "
                                   "for a point-cloud file")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        fh = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    return fh, int(st.st_size)


def read_regular(path: str | os.PathLike, fname: str | None = None) -> bytes:
    """The bytes of a regular file of bounded size (see :func:`open_regular`).

    At most the size ``fstat`` reported is read, so a file that grows while it is read cannot
    make the reader allocate more.
    """
    fh, size = open_regular(path, fname)
    with fh:
        return fh.read(size)


# ---------------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------------
def _tmp_pattern(target: str) -> re.Pattern[str]:
    return re.compile(r"^\." + re.escape(target) + r"\.graspkit-(\d+)-[A-Za-z0-9_]+\.tmp$")


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):  # another user's process (or no signal support): alive
        return True
    return True


def stale_temp_files(path: str | os.PathLike, *, max_age: float | None = None) -> list[Path]:
    """The graspkit temporary files of target ``path`` that no live write owns.

    A temporary file ``.<name>.graspkit-<pid>-<random>.tmp`` is stale when process ``pid`` no
    longer exists, or when it is older than ``max_age`` seconds (default :data:`STALE_TMP_SECONDS`,
    which covers a pid reused by an unrelated process).  Files of this process are never stale.
    """
    p = Path(path)
    directory = p.parent if str(p.parent) else Path(".")
    limit = STALE_TMP_SECONDS if max_age is None else float(max_age)
    pattern = _tmp_pattern(p.name)
    now = time.time()
    out: list[Path] = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return out
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None:
            continue
        pid = int(m.group(1))
        if pid == os.getpid():
            continue
        try:
            age = now - entry.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        if not _pid_alive(pid) or age > limit:
            out.append(Path(entry.path))
    return out


def _remove_stale(path: Path) -> None:
    for tmp in stale_temp_files(path):
        try:
            tmp.unlink()
        except OSError:  # removed by a concurrent writer, or not ours to remove
            pass


def _write_chunk(fh: Any, chunk: bytes) -> None:
    """Write one chunk (the single low-level write of :func:`atomic_write`)."""
    fh.write(chunk)


def atomic_write(path: Path, chunks: Iterable[bytes]) -> None:
    """Write ``chunks`` to a temporary file beside ``path``, fsync it, then rename it onto ``path``.

    On any exception (or interrupt) the temporary file is removed and an existing ``path`` is
    left as it was.  Stale temporary files of ``path`` (see :func:`stale_temp_files`) are removed
    first.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    _remove_stale(path)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.graspkit-{os.getpid()}-", suffix=".tmp",
                                   dir=directory)
        with os.fdopen(fd, "wb") as fh:
            for chunk in chunks:
                _write_chunk(fh, chunk)
            fh.flush()
            os.fsync(fh.fileno())
        try:  # mkstemp makes 0600 files; give the result the permissions a plain open() would
            mode = path.stat().st_mode & 0o777
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename).

    The one atomic writer of the package: model files and reports use it too, so an interrupted
    write never leaves a half-written file under the target name.
    """
    atomic_write(Path(path), [bytes(data)])


def atomic_savez(path: str | os.PathLike, *, compressed: bool = True, **arrays: Any) -> Path:
    """``np.savez(_compressed)`` through :func:`atomic_write_bytes`; returns the path written.

    Like NumPy, a path without the ``.npz`` suffix gets it appended.
    """
    import io as _io

    p = Path(path)
    if p.suffix != ".npz":
        p = p.with_name(p.name + ".npz")
    buf = _io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    atomic_write_bytes(p, buf.getvalue())
    return p
