"""Reading and writing files through the registered image formats.

A format is chosen by the file's extension; formats from plugins take
precedence over the built-in OpenImageIO one.  Every write is atomic: the
file is written under a temporary name in the target folder, then renamed over
the target, so a failure leaves any previous file intact and no partial file.
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import tempfile
import traceback
from pathlib import Path

import numpy as np

from .. import plugins
from ..document import Document
from ..errors import PosecoreError
from ..headers import check_png
from ..limits import Limits, check_regular_file
from ..pixels import to_straight_float
from .verify import verify_written


def format_for(path: str | Path, purpose: str = "read"):
    """The image format strategy that reads (``purpose="read"``) or writes a file like ``path``."""
    return _entry_for(path, purpose).strategy


def _entry_for(path: str | Path, purpose: str) -> plugins.Entry:
    ext = Path(path).suffix.lower().lstrip(".")
    if not ext:
        raise PosecoreError(f"cannot tell the image format of {str(path)!r}: it has no extension")
    reg = plugins.registry().families["image_formats"]
    candidates = [e for e in reg.values() if ext in getattr(e.strategy, "extensions", ())]
    candidates.sort(key=lambda e: e.plugin == "formats")  # plugins first, built-in last
    for entry in candidates:
        if getattr(entry.strategy, f"can_{purpose}", True):
            return entry
    known = sorted({x for e in reg.values() for x in getattr(e.strategy, "extensions", ())})
    what = "read" if purpose == "read" else "write"
    raise PosecoreError(f"unsupported image format '.{ext}' for {str(path)!r}: cannot {what} it (known: {', '.join(known)})")


def read_document(path: str | Path, limits: Limits | None = None) -> Document:
    """Read an image file (flat or layered) into a :class:`Document`."""
    path = Path(path)
    limits = limits or Limits.from_env()
    if not path.exists():
        raise PosecoreError(f"input file not found: {path}")
    if path.is_dir():
        raise PosecoreError(f"input is a folder, not an image: {path}")
    check_regular_file(path, "input")
    entry = _entry_for(path, "read")
    check_claimed_size(path, limits)
    with quiet_native_stderr():  # what read() returns is checked (naming the plugin)
        return plugins.registry().get("image_formats", entry.name).read(path, limits)


def write_document(path: str | Path, document: Document) -> None:
    """Write a document atomically (temp file in the target folder + rename).

    The written temp file is flushed, re-opened and checked (:func:`verify_written`)
    before it is renamed over the target; on any failure, and on SIGINT/SIGTERM/SIGHUP
    (the CLI turns those into exceptions), the temp file is removed and the previous
    output stays as it was.
    """
    path = Path(path)
    fmt = format_for(path, "write")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise PosecoreError(f"output folder does not exist: {folder}")
    if path.is_dir():
        raise PosecoreError(f"output {path} is a folder, not a file")
    tmp, held = new_temp(path, folder, temp_prefix(path.name, path.suffix))
    try:
        release_signals(held)  # a signal that came since the temp file was made unwinds from here: removed below
        try:
            with quiet_native_stderr():
                fmt.write(Path(tmp), document)
            _fsync(tmp)
            verify_written(Path(tmp), fmt)
            os.chmod(tmp, _mode_for(path))
            os.replace(tmp, path)
        except PosecoreError as exc:  # name the file the user asked for, not the temp file
            raise PosecoreError(str(exc).replace(str(tmp), str(path))) from None
        except OSError as exc:  # disk full, permissions, ...: bad luck, not a bug
            raise PosecoreError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


#: the signals that unwind the CLI (SIGINT as KeyboardInterrupt, SIGTERM/SIGHUP as cli.Terminated)
UNWINDING = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def new_temp(path: Path, folder: Path, prefix: str) -> tuple[str, object]:
    """A new empty temp file for ``path`` in ``folder``, and the signal mask to restore.

    The unwinding signals are held from before the file exists: the caller enters the ``try``
    that removes the file, then calls :func:`release_signals` in it, so a signal arriving just
    as the file is made cannot leave it behind (it used to, between ``mkstemp`` and the ``try``).
    """
    try:
        held = signal.pthread_sigmask(signal.SIG_BLOCK, UNWINDING)
    except (AttributeError, ValueError, OSError):  # no pthread_sigmask on this platform
        held = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=path.suffix, dir=folder)
    except OSError as exc:  # a read-only folder, no space for even an empty file, ...
        release_signals(held)
        raise PosecoreError(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    return tmp, held


def release_signals(held) -> None:
    """Restore the signal mask :func:`new_temp` saved (held signals are delivered now)."""
    if held is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


def temp_prefix(name: str, suffix: str) -> str:
    """``.<name>.`` for the temp file, ``name`` cut so that the whole temp name
    (``.<name>.<8 random><suffix>``) stays within the usual 255-byte limit of a file name."""
    room = 255 - 2 - 8 - len(os.fsencode(suffix))
    while name and len(os.fsencode(name)) > room:
        name = name[:-1]
    return f".{name}."


def _mode_for(path: Path) -> int:
    """The permissions a new file would get (or the replaced file's own)."""
    try:
        return os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def read_straight(path: str | Path, limits: Limits | None = None) -> tuple[np.ndarray, object]:
    """A flat image as straight float32 (H, W, C) plus its pixel format (for masks)."""
    values, fmt = read_flat_stored(path, limits)
    return to_straight_float(values, fmt), fmt


def read_flat_stored(path: str | Path, limits: Limits | None = None) -> tuple[np.ndarray, object]:
    """A flat image's stored values (its own dtype, straight alpha) plus its pixel format: a
    caller that needs a window converts only it (:func:`~posecore.pixels.to_straight_float`)."""
    from .oiio import read_stored
    limits = limits or Limits.from_env()
    check_regular_file(Path(path), "image")
    check_claimed_size(Path(path), limits)
    with quiet_native_stderr():
        return read_stored(Path(path), limits)


def _fsync(path) -> None:
    """Flush a written file to the disk before it is renamed over the target."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def check_claimed_size(path: Path, limits: Limits) -> None:
    """Apply the pixel cap and the memory budget to the size a PNG's header claims,
    before any decoder sees it.

    (OpenImageIO refuses absurd headers itself, with a message that depends on the
    machine's memory; posecore's own caps come first and are configurable.)
    """
    try:
        with open(path, "rb") as f:
            head = f.read(26)
    except OSError as exc:
        raise PosecoreError(f"cannot read image {path}: {exc.strerror or exc}") from None
    check_png(path, head, limits)


@contextlib.contextmanager
def quiet_native_stderr():
    """Silence what C libraries print on file descriptor 2 (``libpng error: ...``).

    Their failures come back as return codes that become one :class:`PosecoreError`
    line; their own printing would add a second, unformatted line.
    """
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no stderr at all (GUI hosts)
        yield
        return
    try:
        sink = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        os.close(saved)
        yield
        return
    try:
        os.dup2(sink, 2)
        try:
            yield
        except BaseException as exc:
            # native objects the failed call still holds (in its frames' locals) are freed
            # now, while fd 2 is silenced, not when the error is reported
            traceback.clear_frames(exc.__traceback__)
            raise
        finally:
            os.dup2(saved, 2)
    finally:
        os.close(sink)
        os.close(saved)
