"""posecore's built-in warpers, registered like any plugin's."""
from ..plugins import hookimpl
from .forward import ForwardWarper
from .mesh import MeshWarper


@hookimpl
def posecore_register_warpers(register):
    register(MeshWarper())
    register(ForwardWarper())
