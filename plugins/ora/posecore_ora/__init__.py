"""OpenRaster (.ora) for posecore: an out-of-core plugin registered through the
``posecore`` entry-point group (see this package's ``pyproject.toml``).

It reads and writes OpenRaster 0.0.5: ``mimetype`` first and stored,
``stack.xml`` with nested stacks, one PNG per paint layer (8 or 16 bit),
``mergedimage.png`` and ``Thumbnails/thumbnail.png``.  posecore's private
files (``Document.attachments``, e.g. the re-editable rig) travel under
``posecore/`` inside the archive, where other OpenRaster readers ignore them.
The reader and writer (:mod:`.ora`) are imported on first use; :mod:`.header`
reads the sizes alone, cheaply.
"""
from pathlib import Path

from posecore.plugins import hookimpl

__all__ = ["OraFormat", "read_ora", "write_ora", "posecore_register_image_formats"]


def __getattr__(name):
    if name in ("read_ora", "write_ora"):
        from . import ora
        return getattr(ora, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class OraFormat:
    """The ``ora`` image format strategy."""

    name = "ora"
    extensions = ("ora",)
    can_read = True
    can_write = True
    layered = True  # the CLI writes the whole layer stack, not just the composite

    def read(self, path: Path, limits):
        from .ora import read_ora
        return read_ora(Path(path), limits)

    def write(self, path: Path, document) -> None:
        from .ora import write_ora
        write_ora(Path(path), document)

    def header(self, path: Path, limits) -> list[tuple[int, int, int, str]]:
        """``(width, height, channels, dtype)`` of the canvas, then of every layer."""
        from .header import header_rows
        return header_rows(Path(path), limits)


@hookimpl
def posecore_register_image_formats(register):
    register(OraFormat())
