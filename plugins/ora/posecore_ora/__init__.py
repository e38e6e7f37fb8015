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
import posecore
from posecore.formats.base import lazy_module_attributes

__all__ = ["OraFormat", "read_ora", "write_ora", "posecore_register_image_formats"]
__getattr__ = lazy_module_attributes(__name__, {"read_ora": ".ora", "write_ora": ".ora"})


class OraFormat(posecore.FormatBase):
    """The ``ora`` image format strategy: the whole layer stack is written."""

    name = "ora"
    extensions = ("ora",)
    reader = "posecore_ora.ora:read_ora"
    writer = "posecore_ora.ora:write_ora"
    header_reader = "posecore_ora.header:header_rows"


@posecore.hookimpl
def posecore_register_image_formats(register):
    register(OraFormat())
