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

import posecore
from posecore.formats.base import lazy_module_attributes

from .header import header_rows, read_header

__all__ = ["PsdFormat", "PsbFormat", "read_psd", "write_psd", "read_header", "stored_composite",
           "posecore_register_image_formats"]
# the reader and writer (psd-tools, numpy) are imported on first use
__getattr__ = lazy_module_attributes(__name__, {"read_psd": ".read", "stored_composite": ".read",
                                                "write_psd": ".write"})


class PsdFormat(posecore.FormatBase):
    """The ``psd`` image format strategy: the whole layer stack is written; the header rows
    come from the file's header and layer records (no pixel is decoded)."""

    name = "psd"
    extensions = ("psd",)
    reader = "posecore_psd.read:read_psd"
    writer = "posecore_psd.write:write_psd"
    header_reader = "posecore_psd.header:header_rows"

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
    writer = ""


@posecore.hookimpl
def posecore_register_image_formats(register):
    register(PsdFormat())
    register(PsbFormat())
