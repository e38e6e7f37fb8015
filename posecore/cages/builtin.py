"""posecore's built-in cage generators, registered like any plugin's."""
from ..plugins import hookimpl
from .bones import BonesCage
from .bones_rigid import BonesRigidCage


@hookimpl
def posecore_register_cage_generators(register):
    register(BonesCage())
    register(BonesRigidCage())
