"""Atomic, loss-free writes (issue 7): the output goes to a temporary file in the target
folder and is renamed into place; a failure injected in the middle of a write leaves any
previous output intact and no partial or temporary file."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pytest

import posecore
from posecore import PosecoreError, write_document
from posecore.cli import main
from posecore.data import PixelFormat
from posecore.document import Document
from posecore.formats import format_for

from helpers import require
from test_bad_input import GOOD, bar, bar_pixels, write_spec

PREVIOUS = b"previous output, must survive\n"


def document(value=0.5) -> Document:
    px = bar_pixels().astype(np.float32) / 255 * value
    return Document.single(px, PixelFormat("uint8", 4, True), "ink")


def listing(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


def failing_write(exc, seen):
    """A format write that writes half a file to the path it is given, then fails."""
    def write(path, doc):
        seen.append(Path(path))
        Path(path).write_bytes(b"\x89PNG\r\n\x1a\n half a file")
        raise exc
    return write


@pytest.mark.parametrize("ext", ["png", "tif", "exr", "ora"])
@pytest.mark.parametrize("exc, message", [
    (OSError(errno.ENOSPC, "No space left on device"), "cannot write {out}: No space left on device"),
    (OSError(errno.EIO, "Input/output error"), "cannot write {out}: Input/output error"),
])
def test_failure_mid_write_keeps_previous_output(tmp_path, monkeypatch, ext, exc, message):
    try:
        fmt = format_for(f"x.{ext}", "write")
    except PosecoreError:
        require(f"no format registered for .{ext}")
    out = tmp_path / f"out.{ext}"
    out.write_bytes(PREVIOUS)
    seen = []
    monkeypatch.setattr(fmt, "write", failing_write(exc, seen))
    with pytest.raises(PosecoreError) as info:
        write_document(out, document())
    assert str(info.value) == message.format(out=out)
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == [out.name]
    # the format was handed a temporary file in the target folder, never the target
    assert len(seen) == 1 and seen[0].parent == tmp_path and seen[0] != out


def test_format_error_names_the_target_not_the_temp_file(tmp_path, monkeypatch):
    fmt = format_for("x.png", "write")
    out = tmp_path / "out.png"

    def write(path, doc):
        Path(path).write_bytes(b"partial")
        raise PosecoreError(f"cannot write {path}: the encoder gave up")
    monkeypatch.setattr(fmt, "write", write)
    with pytest.raises(PosecoreError) as info:
        write_document(out, document())
    assert str(info.value) == f"cannot write {out}: the encoder gave up"
    assert listing(tmp_path) == []


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), MemoryError(), RuntimeError("a bug")])
def test_interrupt_or_bug_mid_write_cleans_up(tmp_path, monkeypatch, exc):
    fmt = format_for("x.png", "write")
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)
    monkeypatch.setattr(fmt, "write", failing_write(exc, []))
    with pytest.raises(type(exc)):
        write_document(out, document())
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == ["out.png"]


def test_failure_in_the_rename_cleans_up(tmp_path, monkeypatch):
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)

    def replace(src, dst):
        raise OSError(errno.EXDEV, "Invalid cross-device link")
    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(PosecoreError) as info:
        write_document(out, document())
    assert str(info.value) == f"cannot write {out}: Invalid cross-device link"
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == ["out.png"]


def test_real_write_failure_from_the_encoder(tmp_path):
    """A document the PNG encoder refuses (0x0): the real OpenImageIO path fails, the message
    names the target (not the temporary file) and nothing is left behind."""
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)
    bad = Document.single(np.zeros((0, 0, 4), np.float32), PixelFormat("uint8", 4, True), "x")
    with pytest.raises(PosecoreError) as info:
        write_document(out, bad)
    assert str(info.value).startswith(f"cannot write {out}: ")
    assert ".out.png." not in str(info.value)
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == ["out.png"]


def test_success_replaces_and_keeps_permissions(tmp_path):
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)
    os.chmod(out, 0o640)
    write_document(out, document())
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert os.stat(out).st_mode & 0o777 == 0o640
    assert listing(tmp_path) == ["out.png"]


def test_new_file_gets_umask_permissions(tmp_path):
    old = os.umask(0o027)
    try:
        write_document(tmp_path / "new.png", document())
    finally:
        os.umask(old)
    assert os.stat(tmp_path / "new.png").st_mode & 0o777 == 0o640


def test_output_is_a_folder(tmp_path):
    (tmp_path / "out.png").mkdir()
    with pytest.raises(PosecoreError) as info:
        write_document(tmp_path / "out.png", document())
    assert str(info.value) == f"output {tmp_path / 'out.png'} is a folder, not a file"
    assert listing(tmp_path) == ["out.png"] and listing(tmp_path / "out.png") == []


def test_cli_failure_mid_write(tmp_path, monkeypatch, capsys):
    """Through the command: exit 2, one line, the previous output and the input untouched."""
    bar(tmp_path)
    write_spec(tmp_path, GOOD)
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)
    before_input = (tmp_path / "in.png").read_bytes()
    fmt = format_for("x.png", "write")
    monkeypatch.setattr(fmt, "write", failing_write(OSError(errno.ENOSPC, "No space left on device"), []))
    monkeypatch.chdir(tmp_path)
    code = main(["pose", "in.png", "-s", "spec.json", "-o", "out.png"])
    err = capsys.readouterr().err
    assert (code, err) == (2, "posecore: error: cannot write out.png: No space left on device\n")
    assert out.read_bytes() == PREVIOUS
    assert (tmp_path / "in.png").read_bytes() == before_input
    assert listing(tmp_path) == ["in.png", "out.png", "spec.json"]


def test_cli_force_over_the_input_failing_mid_write(tmp_path, monkeypatch, capsys):
    """--force onto the input itself: a failed write must not destroy the input."""
    bar(tmp_path)
    write_spec(tmp_path, GOOD)
    before = (tmp_path / "in.png").read_bytes()
    fmt = format_for("x.png", "write")
    monkeypatch.setattr(fmt, "write", failing_write(OSError(errno.ENOSPC, "No space left on device"), []))
    monkeypatch.chdir(tmp_path)
    code = main(["pose", "in.png", "-s", "spec.json", "-o", "in.png", "--force"])
    assert code == 2
    assert capsys.readouterr().err == "posecore: error: cannot write in.png: No space left on device\n"
    assert (tmp_path / "in.png").read_bytes() == before
    assert listing(tmp_path) == ["in.png", "spec.json"]


def test_cli_writes_through_a_temp_file_in_the_target_folder(tmp_path, monkeypatch, capsys):
    """Watch the real write: the bytes go to a hidden file next to the target, then one rename."""
    bar(tmp_path)
    write_spec(tmp_path, GOOD)
    (tmp_path / "sub").mkdir()
    renames = []
    real_replace = os.replace

    def replace(src, dst):
        renames.append((Path(src), Path(dst)))
        assert Path(src).is_file() and Path(src).stat().st_size > 0
        return real_replace(src, dst)
    monkeypatch.setattr(os, "replace", replace)
    monkeypatch.chdir(tmp_path)
    assert main(["pose", "in.png", "-s", "spec.json", "-o", "sub/out.png"]) == 0
    assert len(renames) == 1
    src, dst = renames[0]
    assert dst == Path("sub/out.png")
    assert src.parent.resolve() == (tmp_path / "sub").resolve() and src.name.startswith(".out.png.")
    assert listing(tmp_path / "sub") == ["out.png"]


def test_no_room_for_the_temp_file(tmp_path, monkeypatch):
    """Even creating the temporary file can fail (read-only folder): one clear error, nothing touched."""
    import tempfile
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)

    def mkstemp(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system")
    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    with pytest.raises(PosecoreError) as info:
        write_document(out, document())
    assert str(info.value) == f"cannot write {out}: Read-only file system"
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == ["out.png"]


def test_native_library_chatter_is_silenced_and_stderr_restored(capfd):
    """libpng prints its own 'libpng error: ...' on fd 2; posecore silences it during reads and
    writes (its failure still becomes one error line) and gives fd 2 back afterwards."""
    from posecore.formats import quiet_native_stderr
    capfd.readouterr()
    with quiet_native_stderr():
        os.write(2, b"libpng error: IDAT: CRC error\n")
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"


@pytest.mark.parametrize("writer", ["still", "animated"])
def test_a_signal_just_as_the_temp_file_is_made_leaves_nothing(tmp_path, monkeypatch, writer):
    """SIGTERM delivered the moment the temp file exists (before the write's cleanup is armed):
    the unwinding signals are held until it is, so nothing is left behind and the previous output
    survives (the sigterm-mid-write catalogue rows hit this window under load)."""
    import signal
    import tempfile

    from posecore.cli import Terminated, _terminate

    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        made = real(*args, **kwargs)
        signal.raise_signal(signal.SIGTERM)  # runs the handler at once unless the signal is held
        return made
    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    old = signal.signal(signal.SIGTERM, _terminate)
    out = tmp_path / ("out.png" if writer == "still" else "out.webp")
    out.write_bytes(PREVIOUS)
    try:
        with pytest.raises(Terminated):
            if writer == "still":
                write_document(out, document())
            else:
                from posecore.animated_files import atomic
                with atomic(out) as tmp:
                    tmp.write_bytes(b"frames")
    finally:
        signal.signal(signal.SIGTERM, old)
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == [out.name]


def test_a_signal_as_the_encoder_opens_its_file_prints_no_second_line(tmp_path, monkeypatch, capfd):
    """An interrupt landing the moment OpenImageIO has opened the temp file (before any row is
    written): the half-made PNG is closed while native stderr is silenced, so libpng's
    "No IDATs written into file" never follows posecore's one error line (the sighup-mid-write
    catalogue row caught it in CI), and nothing is left behind."""
    import gc

    import posecore.formats.oiio as oiio_format
    real = oiio_format.oiio.ImageOutput

    class Interrupted:
        def __init__(self, out):
            self.out = out

        def open(self, *args):
            self.out.open(*args)
            raise KeyboardInterrupt      # as the CLI's SIGINT handler would, right after open()

        def __getattr__(self, name):
            return getattr(self.out, name)

    class Outputs:
        @staticmethod
        def create(*args):
            return Interrupted(real.create(*args))
    monkeypatch.setattr(oiio_format.oiio, "ImageOutput", Outputs)
    out = tmp_path / "out.png"
    out.write_bytes(PREVIOUS)
    capfd.readouterr()
    with pytest.raises(KeyboardInterrupt) as info:
        write_document(out, document())
    del info
    gc.collect()
    assert capfd.readouterr().err == ""
    assert out.read_bytes() == PREVIOUS
    assert listing(tmp_path) == ["out.png"]
