"""posecore's built-in weight solvers, registered like any plugin's."""
from ..plugins import hookimpl
from .grid import GridSolver
from .harmonic import HarmonicSolver


@hookimpl
def posecore_register_weight_solvers(register):
    register(HarmonicSolver())
    register(GridSolver())
