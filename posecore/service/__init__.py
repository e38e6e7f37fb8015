"""posecore as a service: one long-lived worker process that application adapters talk to.

Krita and GIMP run plug-ins in their own Python (whatever version and build they ship), which
cannot import posecore's compiled dependencies.  So an adapter imports only
:mod:`posecore.service.client` (standard library, Python 3.8+, one file that ``posecore install``
copies into the plug-in) and the engine runs in posecore's own environment as
``python -m posecore.service``.

Protocol, version 1
-------------------
Requests and replies are JSON objects, one per line, on the worker's stdin and stdout::

    -> {"id": 7, "op": "preview", "layer": "L", "parts": [...]}
    <- {"id": 7, "progress": 0.5, "message": "left arm: pose"}        (zero or more)
    <- {"id": 7, "ok": true, "warnings": [], ...}                      (exactly one)
    <- {"id": 7, "ok": false, "error": "the selection is empty ...", "kind": "input", "warnings": []}

``error`` is one line for the user; ``kind`` is ``input`` (bad input: show it) or ``internal``
(a bug).  ``warnings`` are one-line messages about a result that may surprise (a pose folding
the cage, a fill falling back).  Pixels never travel in JSON: they sit in shared memory blocks
(:mod:`multiprocessing.shared_memory`) that the worker creates, owns and unlinks, referred to as
``{"buffer": NAME, "offset": BYTES, "nbytes": BYTES}``.  Pixel formats are
``{"dtype": "uint8"|"uint16"|"half"|"float", "order": "RGBA"|"BGRA"}``, 4 channels, straight
alpha - what the application stores.  Rectangles are ``[x, y, w, h]`` in the layer's pixels.

==============  ===========================================================================
op              request fields -> reply fields
==============  ===========================================================================
``hello``       ``protocol`` -> ``protocol``, ``posecore``, ``python``, ``fills``,
                ``default_fill``, ``modes``, ``default_mode``
``buffer``      ``size`` -> ``buffer``, ``size``: a block to upload into (the previous
                upload block is freed)
``layer_open``  ``layer`` (a key), ``size`` [W, H], ``format``; optionally ``window`` rect and
                a buffer reference: the pixels of that window (replacing the previous one);
                ``keep`` false: the application shows the layer afresh
``rig``         ``layer``, ``part`` (a key), ``name``, ``bones``, ``selection``:
                ``{"rect", buffer reference}`` (one byte of coverage per pixel of ``rect``),
                ``options`` (spec keys: cage_generator, solver, ...) -> ``cage``, ``box``
``pose``        ``part``, ``joints``, ``mode`` -> ``cage`` (posed), ``folded``
``preview``     ``layer``, ``parts`` [{part, joints, mode}] bottom first, ``full``, ``draft``,
                ``split`` -> ``rect`` + buffer reference: the layer's pixels there with the
                parts posed (vacated area left empty), the rectangle that changed since the
                last preview; ``cages``, ``folded``, ``draft`` (half resolution while
                dragging large parts).  ``split``: the posed parts alone over ``rect``, and
                ``base_rect`` + ``base`` (reference): the layer with the parts taken off.
                Optional ``step`` k (a draft, not split): the view shows 1/k of the layer's
                pixels -> the frame at 1/k, ``step`` in the reply (``rect`` in layer pixels,
                multiples of k; the pixels (w/k) x (h/k)); without it, as before
``apply``       ``layer``, ``parts`` [{part, joints, mode, name}] bottom first, ``fill``,
                ``name`` -> ``layers`` [{role "part"|"filled", name, rect, buffer
                reference}] (parts top first, then the filled layer), ``window``
``drop``        ``part`` and / or ``layer``: forget them
``shutdown``    (no reply) the worker frees its blocks and exits
==============  ===========================================================================

``rig``, ``preview`` and ``apply`` may answer ``{"ok": true, "need": rect}`` instead: the worker
needs the layer's pixels over ``rect`` first (``layer_open``), then the same request again.
The client does that round trip itself, reading pixels through a callback, so an adapter
sends only the windows the work needs - never the whole canvas.
"""
from .client import PROTOCOL, Client, ServiceError  # noqa: F401


def client_source():
    """The client module's file, which ``posecore install`` copies into application plug-ins."""
    from pathlib import Path
    return Path(__file__).with_name("client.py")
