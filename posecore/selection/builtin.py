"""posecore's built-in selection sources, registered like any plugin's."""
from ..plugins import hookimpl
from .alpha import AlphaSource
from .lasso import PolygonSource
from .mask import MaskSource
from .wand import WandSource


@hookimpl
def posecore_register_selection_sources(register):
    register(PolygonSource())
    register(AlphaSource())
    register(MaskSource())
    register(WandSource())
