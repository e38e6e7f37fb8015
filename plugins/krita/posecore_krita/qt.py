"""The plugin's only door to Qt.

Krita 5 ships PyQt5; Qt6 builds of Krita expose ``pykrita.qt_major_version()``
and ship PyQt6.  Every other module imports Qt names from here, so a port to
Krita 6 touches this file only.
"""
from __future__ import annotations


def _qt_major() -> int:
    try:
        import pykrita  # Krita's embedded module; absent outside Krita
        return int(pykrita.qt_major_version())
    except Exception:
        return 5


QT_MAJOR = _qt_major()

if QT_MAJOR >= 6:  # pragma: no cover - exercised only by a Qt6 Krita
    from PyQt6 import QtCore, QtGui, QtWidgets  # noqa: F401
    from PyQt6.QtCore import QEvent, QByteArray, QBuffer, QIODevice, QObject, QPointF, QRectF, QSize, Qt, QTimer, pyqtSignal  # noqa: F401
    from PyQt6.QtGui import QColor, QImage, QPainter, QPainterPath, QPen, QBrush, QPolygonF, QTransform  # noqa: F401
    from PyQt6.QtWidgets import (QApplication, QCheckBox, QComboBox, QHBoxLayout, QLabel, QListWidget,  # noqa: F401
                                 QListWidgetItem, QProgressBar, QPushButton, QSizePolicy, QVBoxLayout,
                                 QWidget, QButtonGroup, QRadioButton, QToolButton, QGridLayout,
                                 QAbstractScrollArea, QMdiArea)
    FORMAT_RGBA8888_PREMULTIPLIED = QImage.Format.Format_RGBA8888_Premultiplied
    FORMAT_ARGB32 = QImage.Format.Format_ARGB32
    FORMAT_ARGB32_PREMULTIPLIED = QImage.Format.Format_ARGB32_Premultiplied
    FORMAT_RGBA64 = QImage.Format.Format_RGBA64
    TRANSPARENT_MOUSE = Qt.WidgetAttribute.WA_TransparentForMouseEvents
    NO_SYSTEM_BG = Qt.WidgetAttribute.WA_NoSystemBackground
    EV_PAINT, EV_RESIZE = QEvent.Type.Paint, QEvent.Type.Resize
    SOURCE_MODE = QPainter.CompositionMode.CompositionMode_Source
    SOURCE_OVER = QPainter.CompositionMode.CompositionMode_SourceOver
    LEFT_BUTTON = Qt.MouseButton.LeftButton
    RIGHT_BUTTON = Qt.MouseButton.RightButton
    SHIFT = Qt.KeyboardModifier.ShiftModifier
    CONTROL = Qt.KeyboardModifier.ControlModifier
    ANTIALIAS = QPainter.RenderHint.Antialiasing
    SMOOTH = QPainter.RenderHint.SmoothPixmapTransform
    NO_BRUSH = Qt.BrushStyle.NoBrush
    NO_PEN = Qt.PenStyle.NoPen
    DASH_LINE = Qt.PenStyle.DashLine
    EXPANDING = QSizePolicy.Policy.Expanding

    def event_pos(event):
        return event.position()

    def wheel_delta(event):
        return event.angleDelta().y()
else:
    from PyQt5 import QtCore, QtGui, QtWidgets  # noqa: F401
    from PyQt5.QtCore import QEvent, QByteArray, QBuffer, QIODevice, QObject, QPointF, QRectF, QSize, Qt, QTimer, pyqtSignal  # noqa: F401
    from PyQt5.QtGui import QColor, QImage, QPainter, QPainterPath, QPen, QBrush, QPolygonF, QTransform  # noqa: F401
    from PyQt5.QtWidgets import (QApplication, QCheckBox, QComboBox, QHBoxLayout, QLabel, QListWidget,  # noqa: F401
                                 QListWidgetItem, QProgressBar, QPushButton, QSizePolicy, QVBoxLayout,
                                 QWidget, QButtonGroup, QRadioButton, QToolButton, QGridLayout,
                                 QAbstractScrollArea, QMdiArea)
    FORMAT_RGBA8888_PREMULTIPLIED = QImage.Format_RGBA8888_Premultiplied
    FORMAT_ARGB32 = QImage.Format_ARGB32
    FORMAT_ARGB32_PREMULTIPLIED = QImage.Format_ARGB32_Premultiplied
    FORMAT_RGBA64 = QImage.Format_RGBA64
    TRANSPARENT_MOUSE = Qt.WA_TransparentForMouseEvents
    NO_SYSTEM_BG = Qt.WA_NoSystemBackground
    EV_PAINT, EV_RESIZE = QEvent.Paint, QEvent.Resize
    SOURCE_MODE = QPainter.CompositionMode_Source
    SOURCE_OVER = QPainter.CompositionMode_SourceOver
    LEFT_BUTTON = Qt.LeftButton
    RIGHT_BUTTON = Qt.RightButton
    SHIFT = Qt.ShiftModifier
    CONTROL = Qt.ControlModifier
    ANTIALIAS = QPainter.Antialiasing
    SMOOTH = QPainter.SmoothPixmapTransform
    NO_BRUSH = Qt.NoBrush
    NO_PEN = Qt.NoPen
    DASH_LINE = Qt.DashLine
    EXPANDING = QSizePolicy.Expanding

    def event_pos(event):
        return event.localPos()

    def wheel_delta(event):
        return event.angleDelta().y()


def to_bytes(data) -> bytes:
    """QByteArray (or bytes) -> bytes."""
    return bytes(data)
