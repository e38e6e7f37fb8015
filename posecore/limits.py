"""Resource limits, each configurable through an environment variable.

=====================  ============================  ==============
limit                  environment variable          default
=====================  ============================  ==============
pixels per image       ``POSECORE_MAX_PIXELS``       100 000 000
decompressed archive   ``POSECORE_MAX_ARCHIVE_BYTES`` 2 GiB
parts per spec         ``POSECORE_MAX_PARTS``        64
joints per part        ``POSECORE_MAX_JOINTS``       64
=====================  ============================  ==============
"""
from __future__ import annotations

import os
from dataclasses import dataclass, replace

from .errors import PosecoreError

_ENV = {
    "max_pixels": "POSECORE_MAX_PIXELS",
    "max_archive_bytes": "POSECORE_MAX_ARCHIVE_BYTES",
    "max_parts": "POSECORE_MAX_PARTS",
    "max_joints": "POSECORE_MAX_JOINTS",
}


@dataclass(frozen=True)
class Limits:
    max_pixels: int = 100_000_000
    max_archive_bytes: int = 2 * 1024**3
    max_parts: int = 64
    max_joints: int = 64

    @classmethod
    def from_env(cls, environ=None) -> "Limits":
        environ = os.environ if environ is None else environ
        values = {}
        for field, var in _ENV.items():
            raw = environ.get(var)
            if raw is None or raw == "":
                continue
            try:
                value = int(raw)
            except ValueError:
                raise PosecoreError(f"{var} must be a whole number, got {raw!r}") from None
            if value <= 0:
                raise PosecoreError(f"{var} must be positive, got {value}")
            values[field] = value
        return replace(cls(), **values)

    def check_pixels(self, width: int, height: int, what: str = "image") -> None:
        if width <= 0 or height <= 0:
            raise PosecoreError(f"{what} has zero size ({width}x{height})")
        if width * height > self.max_pixels:
            raise PosecoreError(
                f"{what} is {width}x{height} = {width * height} pixels, over the pixel cap of "
                f"{self.max_pixels} (set POSECORE_MAX_PIXELS to raise it)")
