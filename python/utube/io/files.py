"""What every utube HDF5 file shares: format names, provenance, the scene as stored,
opening for reading with errors that say what is wrong, and atomic whole-file writes.

The run files (``utube.io``) and the checkpoints (``utube.io.checkpoint``) are built on
this module; it depends on the Scene only.
"""

from __future__ import annotations

import contextlib
import errno
import getpass
import os
import shutil
import uuid

import h5py
import numpy as np

from .._core import __version__
from ..buildinfo import git_revision
from ..errors import RunFileError, WriteError, h5_reason
from ..scene import Scene, SceneError

__all__ = [
    "RUN_FORMAT",
    "CHECKPOINT_FORMAT",
    "FORMAT_VERSION",
    "RunFileError",
    "WriteError",
    "git_revision",
    "open_read",
    "require",
    "read_parameters",
    "write_parameters",
    "atomic_h5",
    "set_attrs",
    "replacing",
    "text",
    "status_value",
    "fsync",
    "h5_reason",
    "ensure_room",
    "reading",
]

RUN_FORMAT = "utube-run"
CHECKPOINT_FORMAT = "utube-checkpoint"
FORMAT_VERSION = 1


# ---- provenance ------------------------------------------------------------------------
def author() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "unknown"


def write_parameters(f: h5py.Group, scene: Scene, seed: int) -> None:
    """The scene (as TOML and as attributes), the seed and the provenance, under
    /parameters."""
    p = f.create_group("parameters")
    p.attrs["scene_toml"] = scene.to_toml()
    p.attrs["seed"] = np.uint64(seed)
    p.attrs["utube_version"] = __version__
    p.attrs["git_revision"] = git_revision()
    sc = p.create_group("scene")
    for name, section in scene.to_dict().items():
        g = sc.create_group(name)
        for key, value in section.items():
            if value is not None:  # as in the TOML: a field that is not set is absent
                g.attrs[key] = value


def read_parameters(f: h5py.File, path: str) -> tuple[Scene, int]:
    """(scene, seed) stored under /parameters."""
    p = f["parameters"]
    text = p.attrs["scene_toml"]
    try:
        scene = Scene.from_toml(text.decode() if isinstance(text, bytes) else str(text))
    except SceneError as exc:
        raise RunFileError(f"{path}: its scene is not valid here: {exc}") from None
    return scene, int(p.attrs["seed"])


# ---- reading -----------------------------------------------------------------------------
def open_read(path, live: bool = False) -> h5py.File:
    """Open a utube file to read. ``live``: a file that a running run holds locked is
    opened without the lock, to watch it; what it shows is the state of its last flush."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} does not exist")
    if os.path.isdir(path):
        raise RunFileError(f"{path} is a directory, not a utube file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        if live and "open in another process" in h5_reason(exc):
            try:
                return h5py.File(path, "r", locking=False)
            except OSError as exc2:
                exc = exc2
        raise RunFileError(f"cannot read {path}: {h5_reason(exc)}") from None


class reading:
    """``with files.reading(path) as f:`` a utube file opened to read, in which any HDF5
    error (a damaged file) comes out as a RunFileError saying what is wrong."""

    def __init__(self, path, live: bool = False):
        self.path = os.fspath(path)
        self.live = live

    def __enter__(self) -> h5py.File:
        self.f = open_read(self.path, self.live)
        return self.f

    def __exit__(self, exc_type, exc, tb):
        try:
            self.f.close()
        except Exception:  # noqa: BLE001 - a damaged file may not close cleanly either
            pass
        if (
            exc_type is not None
            and issubclass(exc_type, (OSError, KeyError, RuntimeError))
            and not issubclass(exc_type, (RunFileError, FileNotFoundError))
        ):
            raise RunFileError(f"cannot read {self.path}: {h5_reason(exc)}") from None
        return False


def require(f: h5py.File, path: str, kind: str) -> None:
    """Refuse a file that is not a utube file of ``kind`` or is of a newer format."""
    fmt = f.attrs.get("utube_format")
    if fmt != kind:
        what = "a utube run file" if kind == RUN_FORMAT else "a utube checkpoint"
        raise RunFileError(f"{path} is not {what}" + (f" (it is a {fmt} file)" if fmt else ""))
    version = int(f.attrs.get("utube_format_version", 0))
    if version > FORMAT_VERSION:
        raise RunFileError(
            f"{path} has format version {version}; this utube reads up to "
            f"{FORMAT_VERSION}: update utube"
        )


# ---- writing -----------------------------------------------------------------------------
# Room kept free beyond what a write itself needs: HDF5 allocates whole chunks and
# metadata blocks, and the status of a run that stops for want of room must still fit.
ROOM_MARGIN = 1 << 20  # bytes


def ensure_room(path, payload: int, whole_file: bool = False, factor: float = 4.0) -> None:
    """Refuse, before writing, a write of about ``payload`` bytes to ``path`` that the
    file system (free space) or the process (RLIMIT_FSIZE) could not take, with room to
    spare (``factor`` times the payload, plus 1 MiB): a write that fails half way leaves
    an HDF5 file whose header points past its end (unreadable), so a run stops while
    its file is still whole. ``whole_file``: the payload is the file's whole size (a
    new file), else it is added to the present size. Raises WriteError with ENOSPC or
    EFBIG."""
    import resource

    path = os.fspath(path)
    need = int(factor * int(payload)) + ROOM_MARGIN
    directory = os.path.dirname(os.path.abspath(path))
    st = os.statvfs(directory)
    free = st.f_bavail * st.f_frsize
    if need > free:
        raise WriteError(
            path,
            OSError(
                errno.ENOSPC,
                f"{os.strerror(errno.ENOSPC)} "
                f"({free} bytes free on the file system, a write here "
                f"needs about {need})",
            ),
        )
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY:
        size = 0 if whole_file or not os.path.exists(path) else os.path.getsize(path)
        if size + need > soft:
            raise WriteError(
                path,
                OSError(
                    errno.EFBIG,
                    f"{os.strerror(errno.EFBIG)} (the "
                    f"process may write files of at most {soft} bytes, "
                    f"this one would need about {size + need})",
                ),
            )


def fsync(path: str) -> None:
    """Make the file at ``path`` durable (os.fsync)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_h5(path, write, edit: bool = False, opener=None):
    """Write an HDF5 file through ``write(h5file)`` so that ``path`` is replaced in one
    rename: a reader, or a run killed at any moment, sees the old file whole or the new
    one whole. ``edit``: ``write`` changes a copy of the file at ``path``, for which the
    caller checks the room (``ensure_room``): HDF5 changes a file's structure (a new
    group, dataset or attribute, a resize) in several writes, and a kill between two of
    them leaves a file that does not open; on a copy renamed into place the change is
    one step. A failure leaves the old file and no temporary; an OSError of the write
    comes out as a WriteError naming ``path``.

    ``opener``: the new file is opened with ``opener(its path)`` before the rename and
    that open file is returned, so that a writer holds it from the moment it appears at
    ``path``: opened after the rename, a reader that got in first (holding HDF5's
    shared lock) would make the writer's open fail."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(directory, f".{os.path.basename(path)}.{uuid.uuid4().hex[:12]}.tmp")
    opened = None
    try:
        # Created by hand rather than with mkstemp, so that the umask sets its mode as
        # for any other output file (mkstemp's is 0600).
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        if edit:
            shutil.copyfile(path, tmp)
        with h5py.File(tmp, "a" if edit else "w") as f:
            write(f)
        fsync(tmp)
        if opener is not None:
            opened = opener(tmp)
        os.replace(tmp, path)
        dfd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(dfd)  # makes the rename itself durable
        finally:
            os.close(dfd)
        return opened
    except BaseException as exc:
        if opened is not None:
            opened.close()
        if os.path.exists(tmp):
            try:
                os.unlink(tmp)
            except OSError:
                pass
        if isinstance(exc, OSError) and not isinstance(exc, FileNotFoundError):
            raise WriteError(path, exc) from None
        raise


@contextlib.contextmanager
def replacing(path):
    """``with replacing(path) as fh:`` a text file (for csv) written beside ``path`` and
    renamed onto it when the block ends without error: a kill leaves the old file or
    the new one, whole."""
    path = os.fspath(path)
    tmp = os.path.join(
        os.path.dirname(os.path.abspath(path)),
        f".{os.path.basename(path)}.{uuid.uuid4().hex[:12]}.tmp",
    )
    try:
        with open(tmp, "w", newline="") as fh:
            yield fh
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def set_attrs(path, attrs: dict) -> None:
    """Set root attributes of a closed HDF5 file so that a kill at any moment leaves it
    whole: in place when every one exists with the same type and shape (HDF5 then
    rewrites one object header, in one write), else on a copy (``atomic_h5``)."""
    path = os.fspath(path)
    with h5py.File(path, "a") as f:
        values = {k: np.asarray(v) for k, v in attrs.items()}
        if all(
            k in f.attrs
            and f.attrs.get_id(k).dtype == v.dtype
            and f.attrs.get_id(k).shape == v.shape
            for k, v in values.items()
        ):
            for k, v in values.items():
                f.attrs.modify(k, v)
            return

    def write(f):
        for k, v in attrs.items():
            f.attrs[k] = v

    ensure_room(path, os.path.getsize(path), whole_file=True, factor=1.0)
    atomic_h5(path, write, edit=True)


# The status of a run file is a fixed-length string, so that changing it rewrites one
# attribute in place (a variable-length one goes to HDF5's global heap: a new
# allocation, several writes).
STATUS_DTYPE = np.dtype("S16")


def status_value(status: str) -> np.ndarray:
    """``status`` as the file stores it."""
    return np.array(status.encode(), dtype=STATUS_DTYPE)


def text(value) -> str:
    """A string attribute as text: fixed-length ones read back as bytes."""
    return value.decode() if isinstance(value, bytes) else str(value)
