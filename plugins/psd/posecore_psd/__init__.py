"""Photoshop documents (.psd, .psb) for posecore: an out-of-core plugin registered
through the ``posecore`` entry-point group (see this package's ``pyproject.toml``).

Reading (:mod:`.read`) gives every layer with its name, offset, opacity,
visibility, blend mode, clipping, mask and group; writing (:mod:`.write`) keeps
every layer posecore did not change as the file's own record, adds the new ones,
and stores posecore's composite as the merged image.  Sizes and caps are checked
from the header and layer records (:mod:`.header`) before psd-tools allocates.
posecore's rig record travels as a plug-in image resource.
"""
from pathlib import Path

from posecore.plugins import hookimpl

from .header import header_rows, read_header

__all__ = ["PsdFormat", "PsbFormat", "read_psd", "write_psd", "read_header", "stored_composite",
           "posecore_register_image_formats"]


def __getattr__(name):  # the reader and writer (psd-tools, numpy) are imported on first use
    if name in ("read_psd", "stored_composite"):
        from . import read
        return getattr(read, name)
    if name == "write_psd":
        from .write import write_psd
        return write_psd
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class PsdFormat:
    """The ``psd`` image format strategy."""

    name = "psd"
    extensions = ("psd",)
    can_read = True
    can_write = True
    layered = True  # the CLI writes the whole layer stack, not just the composite

    def read(self, path: Path, limits):
        from .read import read_psd
        return read_psd(Path(path), limits)

    def write(self, path: Path, document) -> None:
        from .write import write_psd
        write_psd(Path(path), document)

    def header(self, path: Path, limits) -> list[tuple[int, int, int, str]]:
        """``(width, height, channels, dtype)`` of the canvas, then of every layer record,
        from the file's header and layer records (no pixel is decoded)."""
        return header_rows(Path(path), limits)

    def verify(self, path: Path) -> str | None:
        """Why a written PSD's header and layer records do not read back (``None``: they do)."""
        from posecore.errors import PosecoreError
        from posecore.limits import Limits
        unbounded = Limits(max_pixels=1 << 62, max_archive_bytes=1 << 62, max_memory=1 << 62)
        try:
            read_header(Path(path), unbounded)
        except PosecoreError as exc:
            return f"the written PSD does not read back ({str(exc).split(': ', 1)[-1]})"
        return None


class PsbFormat(PsdFormat):
    """Photoshop's large documents (``.psb``): read like a PSD; posecore writes PSD only."""

    name = "psb"
    extensions = ("psb",)
    can_write = False


@hookimpl
def posecore_register_image_formats(register):
    register(PsdFormat())
    register(PsbFormat())
