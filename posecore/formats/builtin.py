"""posecore's built-in image formats, registered like any plugin's."""
from ..plugins import hookimpl
from .oiio import OIIOFormat


@hookimpl
def posecore_register_image_formats(register):
    register(OIIOFormat())
