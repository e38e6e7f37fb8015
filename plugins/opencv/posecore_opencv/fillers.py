"""OpenCV inpainting behind posecore's hole-filler contract.

``fill(layer, hole, avoid)``: ``layer`` is premultiplied float RGBA, ``hole`` the
vacated area, ``avoid`` the pixels never to read (the parts' rest footprints, holding
remnants of the moved parts).  Every method here

* works on a crop: the bounding box of ``hole`` grown by a context margin (half the
  hole's size, at least :data:`MARGIN` px), never the whole canvas;
* treats every ``avoid`` pixel of the crop as missing (zeroed before OpenCV sees it);
* inpaints premultiplied colour and alpha at 8 bits (OpenCV's inpainting of colour
  images is 8-bit), then keeps colour <= alpha;
* changes only ``hole`` pixels of the result.

Methods: ``telea`` and ``ns`` are ``cv2.inpaint`` (Telea 2004, Bertalmio et al. 2001)
with radius :data:`RADIUS`; ``fsr`` / ``fsr-best`` are ``cv2.xphoto.inpaint`` with
``INPAINT_FSR_FAST`` / ``INPAINT_FSR_BEST`` (frequency selective reconstruction) and
``shiftmap`` with ``INPAINT_SHIFTMAP`` (He & Sun 2012), in Lab colour plus alpha.
"""
from __future__ import annotations

import cv2
import numpy as np

import posecore

#: the OpenCV methods offered, by the suffix of their filler name (``opencv-<method>``)
METHODS = ("telea", "ns", "fsr", "fsr-best", "shiftmap")
#: neighbourhood radius of Telea and Navier-Stokes, px
RADIUS = 5
#: least context margin around the hole's bounding box, px
MARGIN = 32
#: mirrored border given to FSR (it leaves pixels within a block of the edge unfilled), px
FSR_BORDER = 16


def _box(hole):
    rows = np.flatnonzero(hole.any(axis=1))
    cols = np.flatnonzero(hole.any(axis=0))
    pad = max(MARGIN, (rows[-1] - rows[0] + 1) // 2, (cols[-1] - cols[0] + 1) // 2)
    h, w = hole.shape
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)))


def _u8(x):
    return np.clip(np.rint(np.asarray(x, np.float64) * 255.0), 0, 255).astype(np.uint8)


def inpaint_rgba(rgba, missing, method):
    """Inpaint the ``missing`` pixels of a premultiplied float RGBA crop with OpenCV.

    Parameters
    ----------
    rgba : (H, W, 4) float ndarray
        Premultiplied RGBA in [0, 1]; ``missing`` pixels are never read.
    missing : (H, W) bool ndarray
    method : str
        One of :data:`METHODS`.

    Returns
    -------
    (H, W, 4) float32 ndarray
        Premultiplied RGBA, colour <= alpha.
    """
    if method not in METHODS:
        raise ValueError(f"unknown OpenCV inpainting method {method!r} (known: {', '.join(METHODS)})")
    img = np.where(missing[..., None], 0.0, np.asarray(rgba, np.float64))
    bgr = np.ascontiguousarray(_u8(img[..., 2::-1]))
    alpha = np.ascontiguousarray(_u8(img[..., 3]))
    mask = missing.astype(np.uint8) * 255
    if method in ("telea", "ns"):
        flag = cv2.INPAINT_TELEA if method == "telea" else cv2.INPAINT_NS
        bgr = cv2.inpaint(bgr, mask, RADIUS, flag)
        alpha = cv2.inpaint(alpha, mask, RADIUS, flag)
    else:
        valid = np.ascontiguousarray(255 - mask)
        if method == "shiftmap":
            lab = cv2.cvtColor(bgr, cv2.COLOR_BGR2Lab)
            src = np.ascontiguousarray(np.dstack([lab, alpha]))
            dst = np.zeros_like(src)
            cv2.xphoto.inpaint(src, valid, dst, cv2.xphoto.INPAINT_SHIFTMAP)
            bgr = cv2.cvtColor(np.ascontiguousarray(dst[..., :3]), cv2.COLOR_Lab2BGR)
            alpha = np.ascontiguousarray(dst[..., 3])
            # ShiftMap can shift a missing (zeroed) pixel into the hole: those it left clear are
            # filled from their neighbours (a clear backdrop around them stays clear)
            left = (missing & (alpha == 0)).astype(np.uint8) * 255
            if left.any():
                bgr = cv2.inpaint(np.ascontiguousarray(bgr), left, RADIUS, cv2.INPAINT_TELEA)
                alpha = cv2.inpaint(alpha, left, RADIUS, cv2.INPAINT_TELEA)
        else:
            algo = cv2.xphoto.INPAINT_FSR_FAST if method == "fsr" else cv2.xphoto.INPAINT_FSR_BEST
            # FSR leaves missing pixels within a block of the crop's edge unfilled (black, clear):
            # give it a mirrored border to work in, then cut it off again
            pad = FSR_BORDER
            bgr_p, alpha_p, valid_p = (cv2.copyMakeBorder(a, pad, pad, pad, pad, cv2.BORDER_REFLECT)
                                       for a in (bgr, alpha, valid))
            out_bgr, out_a = np.zeros_like(bgr_p), np.zeros_like(alpha_p)
            cv2.xphoto.inpaint(bgr_p, valid_p, out_bgr, algo)
            cv2.xphoto.inpaint(alpha_p, valid_p, out_a, algo)
            bgr, alpha = out_bgr[pad:-pad, pad:-pad], out_a[pad:-pad, pad:-pad]
    a = alpha.astype(np.float32) / 255.0
    rgb = bgr[..., ::-1].astype(np.float32) / 255.0
    return np.dstack([np.minimum(rgb, a[..., None]), a]).astype(np.float32)


class OpenCVFiller(posecore.FillerBase):
    """A posecore hole-filler running one of OpenCV's inpainting methods.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`; the filler is named ``opencv-<method>``.
    """

    def __init__(self, method):
        if method not in METHODS:
            raise ValueError(f"unknown OpenCV inpainting method {method!r}")
        self.method = method
        self.name = f"opencv-{method}"

    def box(self, hole, avoid):
        return _box(hole)

    def fill_hole(self, layer, hole, avoid):
        """The crop with ``hole`` inpainted by OpenCV (``posecore.FillerBase`` crops to :meth:`box`,
        adds the hole to ``avoid`` and keeps only the hole's pixels); ``avoid`` is never read."""
        if avoid.all():  # nothing to read: the hole stays clear
            return np.zeros_like(layer)
        return inpaint_rgba(layer.copy(), avoid, self.method)
