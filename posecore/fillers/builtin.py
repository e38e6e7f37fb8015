"""posecore's built-in hole-fillers, registered like any plugin's."""
from ..plugins import hookimpl
from .auto import AutoFiller
from .diffusion import DiffusionFiller
from .exemplar import ExemplarFiller
from .illustration import IllustrationFiller
from .none import NoneFiller


@hookimpl
def posecore_register_hole_fillers(register):
    register(NoneFiller())
    register(DiffusionFiller())
    register(ExemplarFiller())
    register(IllustrationFiller())
    register(AutoFiller())
