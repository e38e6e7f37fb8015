"""On-canvas posing: joints, bones, cage and the live result drawn over Krita's own canvas.

:class:`CanvasOverlay` is a transparent child widget of the active view's canvas widget.  It maps
layer pixels to the canvas the way Krita does (zoom, then rotation and mirroring, the rotated
image's bounding box put at the origin, then the scroll position), so what it draws stays on the
picture at any zoom, pan, rotation or mirroring.  While a part is being placed or posed it takes
the left button (click: a joint; drag: pose), wheel and other buttons go on to Krita.  The live
result is the worker's preview window (the layer with the parts posed, the vacated area shown
as a checkerboard), updated in place, drawn at the view's transform.  While dragging, the worker
renders at the view's resolution (:meth:`CanvasOverlay.step`: a view at 35 % gets frames at 1/2
of the layer's pixels), so a frame costs what the screen shows, not what the document holds.
"""
from __future__ import annotations

import math
import time

from .qt import (ANTIALIAS, EV_RESIZE, FORMAT_ARGB32, FORMAT_ARGB32_PREMULTIPLIED, FORMAT_RGBA64, LEFT_BUTTON, NO_BRUSH,
                 NO_SYSTEM_BG, SHIFT, SMOOTH, SOURCE_MODE, SOURCE_OVER, TRANSPARENT_MOUSE, QAbstractScrollArea,
                 QBrush, QColor, QImage, QMdiArea, QObject, QPainter, QPen, QPointF, QPolygonF, QRectF,
                 QTransform, QWidget, event_pos)

JOINT_RADIUS = 7.0  # screen pixels
CAGE, BONE, JOINT, ROOT = QColor(255, 170, 0), QColor(40, 160, 255), QColor(255, 255, 255), QColor(255, 80, 80)
CANVAS_CLASSES = ("KisQPainterCanvas", "KisOpenGLCanvas2")


_MDI = {}  # id of a Krita main window -> (the window, its QMdiArea)


def mdi_area(window):
    """The QMdiArea of a Krita Window (looked up once per window)."""
    if window is None:
        return None
    qwindow = window.qwindow()
    known = _MDI.get(id(qwindow))
    if known is None or known[0] is not qwindow:
        known = _MDI[id(qwindow)] = (qwindow, qwindow.findChild(QMdiArea))
    return known[1]


def canvas_widget(window):
    """The active view's canvas widget in a Krita Window, or None."""
    if window is None:
        return None
    mdi = mdi_area(window)
    sub = mdi.activeSubWindow() if mdi is not None else None
    if sub is None:
        return None
    for w in sub.findChildren(QWidget):
        if w.metaObject().className() in CANVAS_CLASSES and w.isVisible():
            return w
    return None


def scroll_area(widget):
    while widget is not None and not isinstance(widget, QAbstractScrollArea):
        widget = widget.parentWidget()
    return widget


def view_transform(canvas, size, widget) -> QTransform:
    """Layer pixels -> canvas-widget pixels for a Krita ``Canvas`` of a ``size`` (W, H) image."""
    doc = canvas.view().document()
    res = doc.xRes() if hasattr(doc, "xRes") else doc.resolution()
    scale = canvas.zoomLevel() * 72.0 / (res or 72.0)
    t = QTransform()
    t.rotate(canvas.rotation())
    if canvas.mirror():
        t.scale(-1.0, 1.0)
    t.scale(scale, scale)
    box = t.mapRect(QRectF(0, 0, size[0], size[1]))
    area = scroll_area(widget)
    ox, oy = (area.horizontalScrollBar().value(), area.verticalScrollBar().value()) if area else (0, 0)
    return t * QTransform.fromTranslate(-box.left() - ox, -box.top() - oy)


def frame_image(rect, pixels, fmt):
    """A QImage of a preview window in the layer's format (8 and 16 bit; None for float)."""
    w, h = rect[2], rect[3]
    if fmt["dtype"] == "uint8":  # Krita's BGRA bytes are QImage's ARGB32 words (straight alpha)
        img = QImage(pixels, w, h, 4 * w, FORMAT_ARGB32)
        img._pixels = pixels  # the image reads them in place: keep them alive, no copy
        return img
    if fmt["dtype"] == "uint16":
        return QImage(pixels, w, h, 8 * w, FORMAT_RGBA64).rgbSwapped()  # a new image
    return None


def checker(square: int = 16) -> QBrush:
    """A transparency checkerboard like Krita's (in layer pixels)."""
    tile = QImage(2 * square, 2 * square, FORMAT_ARGB32)
    tile.fill(QColor(255, 255, 255))
    p = QPainter(tile)
    p.fillRect(0, 0, square, square, QColor(220, 220, 220))
    p.fillRect(square, square, square, square, QColor(220, 220, 220))
    p.end()
    return QBrush(tile)


class _Follow(QObject):
    """Keeps the overlay the size of the canvas."""

    def __init__(self, overlay):
        super().__init__(overlay)
        self.overlay = overlay

    def eventFilter(self, obj, event):
        if event.type() == EV_RESIZE:
            self.overlay.setGeometry(obj.rect())
        return False


class CanvasOverlay(QWidget):
    def __init__(self, panel, canvas_widget, view):
        super().__init__(canvas_widget)
        self.panel, self.view = panel, view
        self.setAttribute(NO_SYSTEM_BG, True)
        self.setMouseTracking(False)
        self.setGeometry(canvas_widget.rect())
        self._follow = _Follow(self)
        canvas_widget.installEventFilter(self._follow)
        self._image, self._rect, self._step = None, None, 1  # the live result so far, where, at 1/step
        self._view = None
        self._checker = checker()
        self.paints = 0
        self._frames = self._painted = 0  # frames taken / the last one painted
        self._pending = []  # layer rects of windows taken but not painted yet
        self._drawn = QRectF()  # where the joints and cages were last painted (widget pixels)
        self.frame_paints = []  # when each new frame reached the canvas (the live rate)
        self.show()
        self.raise_()

    @property
    def posing(self):
        return self.panel.posing

    def transform(self) -> QTransform:
        return view_transform(self.view.canvas(), self.posing.rig.size, self.parentWidget())

    def to_image(self, p: QPointF):
        inv, ok = self.transform().inverted()
        q = inv.map(p)
        return q.x(), q.y()

    def scale(self) -> float:
        t = self.transform()
        return max((t.m11() ** 2 + t.m12() ** 2) ** 0.5, 1e-6)

    def step(self) -> int:
        """The 1/k of the layer's resolution nearest the view's, never coarser than 87 % of it
        (a view at 35 % drafts at 1/3; at 50 % to 100 % at 1/2 and 1/1)."""
        return max(1, min(int(math.floor(1.15 / self.scale() + 1e-6)), 16))

    def update_frame(self):
        """Repaint only where the live result or the joints changed (Krita repaints its canvas
        under that area only): the new windows, the joints and cages now and as last painted."""
        t = self.transform()
        box = self._parts_box(t).united(self._drawn)
        for rect in self._pending:
            box = box.united(t.mapRect(QRectF(*rect)))
        self._pending = []
        self.update(box.toAlignedRect().adjusted(-2, -2, 2, 2))

    def _parts_box(self, t) -> QRectF:
        box = QRectF()
        for part in self.posing.rig.parts:
            pts = list(part.cage or []) + list(part.pose or part.bones or [])
            if pts:
                box = box.united(t.map(QPolygonF([QPointF(x, y) for x, y in pts])).boundingRect())
        pad = JOINT_RADIUS + 4
        return box.adjusted(-pad, -pad, pad, pad) if not box.isNull() else box

    def sync_input(self):
        """Take the mouse only while a part of this view's document is placed or posed."""
        part = self.posing.rig.part
        active = part is not None and part.status in ("placing", "ready") and self.panel.isVisible()
        self.setAttribute(TRANSPARENT_MOUSE, not active)

    # ------------------------------------------------------------------ painting
    def paintEvent(self, event):
        posing = self.posing
        if posing.source is None or not posing.rig.parts:
            return
        painter = QPainter(self)
        painter.setRenderHint(ANTIALIAS)
        painter.setRenderHint(SMOOTH)
        t = self.transform()
        painter.setTransform(t)
        self._draw_frame(painter, posing)
        painter.resetTransform()
        for i, part in enumerate(posing.rig.parts):
            self._draw_part(painter, t, part, i == posing.rig.active)
        painter.end()
        self._drawn = self._parts_box(t)
        self.paints += 1
        if self._painted != self._frames:
            self._painted = self._frames
            self.frame_paints.append(time.monotonic())
            del self.frame_paints[:-400]

    def take_frame(self) -> bool:
        """Fold the preview windows that arrived into the live image; True when it changed.

        The image is premultiplied (what QPainter draws without converting) at the pieces'
        resolution, 1/k of the layer's; a fresh frame may change k."""
        pieces, fresh = self.posing.frame.take()
        if fresh:
            if self._rect is not None:
                self._pending.append(self._rect)
            self._image, self._rect = None, None
        for rect, pixels, k in pieces:
            self._pending.append(rect)
            if self._image is not None and k != self._step:
                self._image, self._rect = None, None  # (a fresh frame comes with a new k)
            self._step = k
            img = frame_image((rect[0], rect[1], rect[2] // k, rect[3] // k), pixels, self.posing.fmt)
            if img is None:
                continue
            if self._image is None or not _inside(rect, self._rect):
                box = rect if self._image is None else _union(self._rect, rect)
                grown = QImage(box[2] // k, box[3] // k, FORMAT_ARGB32_PREMULTIPLIED)
                grown.fill(0)
                p = QPainter(grown)
                if self._image is not None:
                    p.drawImage((self._rect[0] - box[0]) // k, (self._rect[1] - box[1]) // k, self._image)
                p.end()
                self._image, self._rect = grown, box
            p = QPainter(self._image)
            x, y = (rect[0] - self._rect[0]) // k, (rect[1] - self._rect[1]) // k
            p.setCompositionMode(SOURCE_MODE)  # this window replaces what was there
            self._checker.setTransform(QTransform.fromTranslate(-self._rect[0], -self._rect[1])
                                       * QTransform.fromScale(1.0 / k, 1.0 / k))
            p.fillRect(x, y, img.width(), img.height(), self._checker)  # the vacated area: transparent
            p.setCompositionMode(SOURCE_OVER)
            p.drawImage(x, y, img)
            p.end()
        if pieces or fresh:
            self._frames += 1
        return bool(pieces) or fresh

    def view_changed(self) -> bool:
        t = self.transform()
        key = (t.m11(), t.m12(), t.m21(), t.m22(), t.dx(), t.dy(), self.width(), self.height())
        if key == self._view:
            return False
        self._view = key
        return True

    def _draw_frame(self, painter, posing):
        """The live result over the windows the worker sent (opaque there: the vacated area
        shows Krita's checkerboard until Apply fills it); elsewhere the canvas shows through."""
        if self._image is None:
            return
        painter.setRenderHint(SMOOTH, False)
        painter.setRenderHint(ANTIALIAS, False)
        k = self._step
        if k != 1:
            painter.setTransform(QTransform.fromScale(k, k) * painter.transform())
        painter.drawImage(QPointF(self._rect[0] / k, self._rect[1] / k), self._image)
        painter.setRenderHint(ANTIALIAS)

    def _draw_part(self, painter, t, part, active):
        cage = part.cage
        if cage and len(cage) >= 3:
            painter.setPen(QPen(CAGE, 2.0 if active else 1.0))
            painter.setBrush(QBrush(NO_BRUSH))
            painter.drawPolygon(QPolygonF([t.map(QPointF(x, y)) for x, y in cage]))
        joints = part.pose or part.bones
        if not joints:
            return
        pts = [t.map(QPointF(x, y)) for x, y in joints]
        painter.setPen(QPen(BONE, 3.0 if active else 1.5))
        for a, b in zip(pts, pts[1:]):
            painter.drawLine(a, b)
        if active:
            for k, p in enumerate(pts):
                painter.setPen(QPen(QColor(0, 0, 0), 1.5))
                painter.setBrush(QBrush(ROOT if k == 0 else JOINT))
                painter.drawEllipse(p, JOINT_RADIUS, JOINT_RADIUS)

    # ------------------------------------------------------------------ input
    def mousePressEvent(self, event):
        if event.button() != LEFT_BUTTON:
            return event.ignore()
        x, y = self.to_image(event_pos(event))
        self.panel.press(x, y, JOINT_RADIUS * 1.8 / self.scale())

    def mouseMoveEvent(self, event):
        if self.posing.rig.dragging:
            x, y = self.to_image(event_pos(event))
            self.panel.drag(x, y, ik=bool(event.modifiers() & SHIFT))
        else:
            event.ignore()

    def mouseReleaseEvent(self, event):
        if event.button() == LEFT_BUTTON:
            self.panel.release()
        else:
            event.ignore()

    def wheelEvent(self, event):
        event.ignore()  # zoom and pan stay Krita's

    def detach(self):
        parent = self.parentWidget()
        if parent is not None:
            parent.removeEventFilter(self._follow)
        self.hide()
        self.deleteLater()


def _inside(inner, outer) -> bool:
    return (outer is not None and outer[0] <= inner[0] and outer[1] <= inner[1]
            and inner[0] + inner[2] <= outer[0] + outer[2] and inner[1] + inner[3] <= outer[1] + outer[3])


def _union(a, b):
    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
    x1, y1 = max(a[0] + a[2], b[0] + b[2]), max(a[1] + a[3], b[1] + b[3])
    return (x0, y0, x1 - x0, y1 - y0)
