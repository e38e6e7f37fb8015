"""Cage generators: bones + selection -> a cage polygon, and posed bones -> posed cage.

A generator subclasses :class:`CageBase` (posing for free) and writes ``build``."""
from .base import CageBase  # noqa: F401
