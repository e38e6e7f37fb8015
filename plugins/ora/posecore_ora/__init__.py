"""OpenRaster (.ora) for posecore: an out-of-core plugin registered through the
``posecore`` entry-point group (see this package's ``pyproject.toml``).

It reads and writes OpenRaster 0.0.5: ``mimetype`` first and stored,
``stack.xml`` with nested stacks, one PNG per paint layer (8 or 16 bit),
``mergedimage.png`` and ``Thumbnails/thumbnail.png``.  posecore's private
files (``Document.attachments``, e.g. the re-editable rig) travel under
``posecore/`` inside the archive, where other OpenRaster readers ignore them.
"""
from posecore.plugins import hookimpl

from .ora import OraFormat, read_ora, write_ora

__all__ = ["OraFormat", "read_ora", "write_ora", "posecore_register_image_formats"]


@hookimpl
def posecore_register_image_formats(register):
    register(OraFormat())
