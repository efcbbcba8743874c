"""The errors a run can raise about its files, shared by the facade and ``utube.io``.

``Simulation.run`` stops on a writer's :class:`WriteError`; ``utube.io`` raises
:class:`RunFileError` for a file it cannot use. They live here, below both, so that
the facade never imports ``utube.io`` (docs/architecture.md).
"""

from __future__ import annotations

import errno
import os

__all__ = ["RunFileError", "WriteError", "h5_reason"]


class RunFileError(ValueError):
    """A file that cannot be used as asked: not a utube run or checkpoint, truncated or
    corrupt, a run of another scene, a run that cannot be resumed, an output that
    cannot be written."""


class WriteError(RunFileError, OSError):
    """Writing a run file or checkpoint failed (disk full, file too large, I/O error,
    permission): the message names the file and the cause. What was written before
    stays readable, and the last checkpoint that was written whole stays valid. Both a
    RunFileError and an OSError."""

    def __init__(self, path, cause: BaseException):
        self.path = os.fspath(path)
        self.cause = cause
        RunFileError.__init__(self, f"cannot write {self.path}: {h5_reason(cause)}")

    def __str__(self) -> str:
        return self.args[0]


def h5_reason(exc: BaseException) -> str:
    """One line saying why HDF5 (or the OS) refused a file."""
    if isinstance(exc, OSError) and exc.errno in (
        errno.ENOSPC,
        errno.EFBIG,
        errno.EIO,
        errno.EACCES,
        errno.EPERM,
        errno.EROFS,
        errno.EDQUOT,
    ):
        detail = exc.strerror if exc.strerror and exc.strerror != os.strerror(exc.errno) else ""
        return f"{detail or os.strerror(exc.errno)} ({errno.errorcode[exc.errno]})"
    text = str(exc)
    low = text.lower()
    if "truncated file" in low:
        return (
            "the file is truncated (shorter than its HDF5 header says: cut off by a crash, "
            "a full disk or an interrupted copy)"
        )
    if (
        "unable to lock file" in low
        or "file locking" in low
        or "resource temporarily unavailable" in low
    ):
        return "it is open in another process (is a run still writing it?)"
    if "file signature not found" in low:
        return "not an HDF5 file"
    if (
        "bad object header" in low
        or "bad local heap" in low
        or "bad symbol table" in low
        or "signature" in low
        or "checksum" in low
        or "corrupt" in low
        or "addr overflow" in low
        or "unable to load" in low
        or "can't synchronously read" in low
        or "bad value" in low
        or "unable to decode" in low
    ):
        return "the file is corrupt (HDF5 cannot read its structure)"
    if isinstance(exc, OSError) and exc.errno:
        return os.strerror(exc.errno)  # h5py's own text is a paragraph of HDF5 internals
    return text.splitlines()[0] if text else type(exc).__name__
