"""Select by a mask image: ``{"op": ..., "mask": "mask.png"}``.

The path resolves against the spec's folder.  The mask must have the layer's
size.  Grey (1-2 channels) masks use their first channel; colour masks use the
mean of R, G, B times alpha.  Values are coverage in [0, 1].
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import PosecoreError


class MaskSource:
    name = "mask"

    def parse(self, raw, where, base_dir):
        if not isinstance(raw, str) or not raw:
            raise PosecoreError(f"{where}: expected a file name")
        path = Path(raw)
        if not path.is_absolute():
            path = Path(base_dir) / path
        if not path.is_file():
            raise PosecoreError(f"{where}: mask file not found: {path}")
        return MaskPath(str(path), raw)

    def coverage(self, params, layer, where):
        from ..formats import read_straight
        try:
            values, fmt = read_straight(params.path)
        except PosecoreError as exc:
            raise PosecoreError(f"{where}: {exc}") from None
        h, w = layer.shape[:2]
        if values.shape[:2] != (h, w):
            raise PosecoreError(f"{where}: mask is {values.shape[1]}x{values.shape[0]}, the layer is {w}x{h}")
        c = values.shape[2]
        if c <= 2:
            return values[..., 0].astype(np.float32)
        grey = values[..., :3].mean(axis=2)
        if c == 4:
            grey = grey * values[..., 3]
        return grey.astype(np.float32)


class MaskPath(str):
    """A resolved mask path that serialises back as written."""

    def __new__(cls, path, written):
        obj = super().__new__(cls, path)
        obj.written = written
        return obj

    @property
    def path(self):
        return str(self)

    def to_json(self):
        return self.written
