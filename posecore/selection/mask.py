"""Select by a mask image: ``{"op": ..., "mask": "mask.png"}``.

The path resolves against the spec's folder.  The mask must have the layer's
size.  Grey (1-2 channels) masks use their first channel; colour masks use the
mean of R, G, B times alpha.  Values are coverage in [0, 1].
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..data import nonzero_box
from ..errors import PosecoreError
from ..pixels import to_straight_float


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
        h, w = layer.shape[:2]
        return self.coverage_in(params, layer, (0, 0, w, h), where)

    def bounds(self, params, layer, where):
        """The box of the mask's nonzero pixels (found on the stored values, kept for
        :meth:`coverage_in`, which reads the file once more only when called without it)."""
        values, fmt = self._read(params, layer, where)
        c = values.shape[2]
        some = values[..., 0] != 0 if c <= 2 else values[..., :3].any(axis=2)
        if c == 4:
            some &= values[..., 3] != 0
        box = nonzero_box(some)
        params.stored = (values, fmt)
        return box if box is not None else (0, 0, 0, 0)

    def coverage_in(self, params, layer, box, where):
        """The mask's coverage of the window ``box``: only that crop of the file's values is converted."""
        stored, params.stored = getattr(params, "stored", None), None
        values, fmt = stored or self._read(params, layer, where)
        x0, y0, x1, y1 = box
        values = to_straight_float(values[y0:y1, x0:x1], fmt)
        c = values.shape[2]
        if c <= 2:
            return values[..., 0].astype(np.float32)
        grey = values[..., :3].mean(axis=2)
        if c == 4:
            grey = grey * values[..., 3]
        return grey.astype(np.float32)


    @staticmethod
    def _read(params, layer, where):
        from ..formats import read_flat_stored
        try:
            values, fmt = read_flat_stored(params.path)
        except PosecoreError as exc:
            raise PosecoreError(f"{where}: {exc}") from None
        h, w = layer.shape[:2]
        if values.shape[:2] != (h, w):
            raise PosecoreError(f"{where}: mask is {values.shape[1]}x{values.shape[0]}, the layer is {w}x{h}")
        if values.ndim == 2:
            values = values[..., None]
        return values, fmt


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
