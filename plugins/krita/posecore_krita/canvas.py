"""The docker's canvas: a zoomable view of the layer with the rig drawn over it."""
from __future__ import annotations

import numpy as np

from .qt import (ANTIALIAS, DASH_LINE, EXPANDING, FORMAT_RGBA8888_PREMULTIPLIED, LEFT_BUTTON,
                 NO_BRUSH, SHIFT, SMOOTH, QBrush, QColor, QImage, QPainter, QPen, QPointF,
                 QPolygonF, QRectF, QSize, QSizePolicy, QWidget, event_pos, wheel_delta)

JOINT_RADIUS = 6.0  # screen pixels
CAGE = QColor(255, 170, 0)
BONE = QColor(40, 160, 255)
JOINT = QColor(255, 255, 255)
ROOT = QColor(255, 80, 80)
OUTLINE = (255, 60, 200, 255)


def to_qimage(pixels: np.ndarray) -> QImage:
    """Premultiplied float RGBA -> a QImage (the array is kept alive on the image)."""
    buf = np.ascontiguousarray(np.rint(np.clip(pixels, 0.0, 1.0) * 255.0).astype(np.uint8))
    h, w = buf.shape[:2]
    img = QImage(buf.data, w, h, 4 * w, FORMAT_RGBA8888_PREMULTIPLIED)
    img._keep = buf
    return img


def outline_qimage(edge: np.ndarray) -> QImage:
    h, w = edge.shape
    buf = np.zeros((h, w, 4), np.uint8)
    buf[edge] = OUTLINE
    buf = np.ascontiguousarray(buf)
    img = QImage(buf.data, w, h, 4 * w, FORMAT_RGBA8888_PREMULTIPLIED)
    img._keep = buf
    return img


class PoseCanvas(QWidget):
    """Shows the source (or the posed preview), the selection outline, cages, bones and joints.

    Left click places joints while a part is being placed; once rigged, left drag
    moves a joint (Shift held: 2-bone IK).  The wheel zooms about the pointer,
    dragging with any other button pans.
    """

    def __init__(self, panel, parent=None):
        super().__init__(parent)
        self.panel = panel
        self.setMinimumSize(QSize(240, 240))
        self.setSizePolicy(QSizePolicy(EXPANDING, EXPANDING))
        self.setMouseTracking(True)
        self.zoom = None  # None: fit
        self.offset = QPointF(0, 0)
        self._source_img = None
        self._preview_img = None
        self._preview_key = None
        self._outline_cache = {}
        self._pan_from = None

    @property
    def controller(self):
        return self.panel.controller

    # -------------------------------------------------------------- mapping
    def scale(self) -> float:
        w, h = self.controller.size
        if not w:
            return 1.0
        if self.zoom is None:
            return min(self.width() / w, self.height() / h)
        return self.zoom

    def origin(self) -> QPointF:
        w, h = self.controller.size
        s = self.scale()
        if self.zoom is None:
            return QPointF((self.width() - w * s) / 2, (self.height() - h * s) / 2)
        return self.offset

    def to_image(self, p: QPointF):
        s, o = self.scale(), self.origin()
        return ((p.x() - o.x()) / s, (p.y() - o.y()) / s)

    def to_screen(self, x: float, y: float) -> QPointF:
        s, o = self.scale(), self.origin()
        return QPointF(o.x() + x * s, o.y() + y * s)

    def set_zoom(self, zoom: float | None, anchor: QPointF | None = None) -> None:
        if zoom is None:
            self.zoom = None
        else:
            anchor = anchor or QPointF(self.width() / 2, self.height() / 2)
            ix, iy = self.to_image(anchor)
            self.zoom = max(0.05, min(32.0, zoom))
            self.offset = QPointF(anchor.x() - ix * self.zoom, anchor.y() - iy * self.zoom)
        self.update()

    def source_changed(self) -> None:
        self._source_img = None
        self._preview_img = None
        self._outline_cache.clear()
        self.update()

    # ---------------------------------------------------------------- paint
    def paintEvent(self, event):
        c = self.controller
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor(60, 60, 60))
        if c is None or c.pixels is None:
            painter.setPen(QColor(220, 220, 220))
            painter.drawText(self.rect().adjusted(8, 8, -8, -8), 0, self.panel.empty_text())
            painter.end()
            return
        painter.setRenderHint(ANTIALIAS)
        painter.setRenderHint(SMOOTH)
        w, h = c.size
        s, o = self.scale(), self.origin()
        target = QRectF(o.x(), o.y(), w * s, h * s)
        self._checker(painter, target)
        preview = c.preview()
        if preview is not None:
            if self._preview_key is not id(preview):
                self._preview_img, self._preview_key = to_qimage(preview), id(preview)
            painter.drawImage(target, self._preview_img)
        else:
            if self._source_img is None:
                self._source_img = to_qimage(c.pixels)
            painter.drawImage(target, self._source_img)
        for i, part in enumerate(c.parts):
            self._draw_part(painter, i, part, i == c.active)
        painter.end()

    def _checker(self, painter, rect):
        painter.fillRect(rect, QColor(200, 200, 200))

    def _draw_part(self, painter, index, part, active):
        key = (index, id(part.coverage))
        img = self._outline_cache.get(key)
        if img is None:
            img = outline_qimage(part.outline())
            self._outline_cache = {k: v for k, v in self._outline_cache.items() if k[0] != index}
            self._outline_cache[key] = img
        w, h = self.controller.size
        s, o = self.scale(), self.origin()
        if active or not part.ready:
            painter.drawImage(QRectF(o.x(), o.y(), w * s, h * s), img)
        cage = self.controller.cage(index)
        if cage is not None and len(cage) >= 3:
            pen = QPen(CAGE, 2.0 if active else 1.0)
            if not active:
                pen.setStyle(DASH_LINE)
            painter.setPen(pen)
            painter.setBrush(QBrush(QColor(255, 170, 0, 40)) if active else QBrush(NO_BRUSH))
            painter.drawPolygon(QPolygonF([self.to_screen(x, y) for x, y in cage]))
            for x, y in cage:
                painter.setBrush(QBrush(CAGE))
                painter.drawEllipse(self.to_screen(x, y), 2.5, 2.5)
        joints = part.pose if part.pose else part.bones
        if not joints:
            return
        painter.setPen(QPen(BONE, 3.0 if active else 1.5))
        pts = [self.to_screen(x, y) for x, y in joints]
        for a, b in zip(pts, pts[1:]):
            painter.drawLine(a, b)
        if not active:
            return
        for k, p in enumerate(pts):
            painter.setPen(QPen(QColor(0, 0, 0), 1.5))
            painter.setBrush(QBrush(ROOT if k == 0 else JOINT))
            painter.drawEllipse(p, JOINT_RADIUS, JOINT_RADIUS)

    # ---------------------------------------------------------------- input
    def mousePressEvent(self, event):
        pos = event_pos(event)
        if event.button() != LEFT_BUTTON:
            self._pan_from = (pos, self.origin(), self.scale())
            return
        x, y = self.to_image(pos)
        self.panel.press(x, y, JOINT_RADIUS * 1.8 / self.scale())

    def mouseMoveEvent(self, event):
        pos = event_pos(event)
        if self._pan_from is not None:
            start, origin, scale = self._pan_from
            self.zoom = scale
            self.offset = QPointF(origin.x() + pos.x() - start.x(), origin.y() + pos.y() - start.y())
            self.update()
            return
        if self.controller is not None and self.controller.dragging:
            x, y = self.to_image(pos)
            self.panel.drag(x, y, ik=bool(event.modifiers() & SHIFT))

    def mouseReleaseEvent(self, event):
        if self._pan_from is not None:
            self._pan_from = None
            return
        self.panel.release()

    def wheelEvent(self, event):
        delta = wheel_delta(event)
        if delta:
            factor = 1.25 if delta > 0 else 0.8
            anchor = event.position() if hasattr(event, "position") else QPointF(event.pos())
            self.set_zoom(self.scale() * factor, anchor)
