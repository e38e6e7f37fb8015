"""The worker loop: read a request line, run it, write its reply line (see :mod:`posecore.service`).

:func:`guarded` is where adapters' errors become messages, by the CLI's rule
(:func:`posecore.errors.describe`): bad input (:class:`~posecore.errors.PosecoreError`) gives
its one line, running out of memory says so, anything else is reported as an internal error in
one line (``POSECORE_DEBUG=1`` adds the traceback on stderr); posecore's warnings are
collected, one line each, never printed.
"""
from __future__ import annotations

import json
import os
import sys
import traceback
import warnings

from ..errors import PosecoreWarning, describe, one_line


def guarded(fn) -> dict:
    """Run ``fn() -> dict`` as a reply: ``ok``, ``warnings`` and, on failure, ``error`` and ``kind``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PosecoreWarning)
        try:
            reply = {"ok": True, **(fn() or {})}
        except Exception as exc:  # the CLI's one line (posecore.errors.describe)
            code, message = describe(exc)
            if code == 1 and os.environ.get("POSECORE_DEBUG"):  # a bug: the traceback for the log
                traceback.print_exc(file=sys.stderr)
            reply = {"ok": False, "kind": "input" if code == 2 else "internal", "error": message}
    found = list(reply.pop("warnings", []))
    for w in caught:
        if issubclass(w.category, PosecoreWarning):
            found.append(one_line(w.message))
    reply["warnings"] = list(dict.fromkeys(found))  # each once, in order
    return reply


class Channel:
    """The protocol's stdout: replies only (stray prints from libraries go to stderr)."""

    def __init__(self):
        self._out = os.fdopen(os.dup(sys.stdout.fileno()), "w", encoding="utf-8", buffering=1)
        os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
        sys.stdout = sys.stderr

    def send(self, message: dict) -> None:
        self._out.write(json.dumps(message, allow_nan=False) + "\n")
        self._out.flush()


def main() -> int:
    channel = Channel()
    try:
        from .session import Session
        session = Session()
    except Exception as exc:  # posecore itself cannot load: say so to the first request
        session, failure = None, f"posecore cannot start in {sys.executable}: {one_line(exc)}"
    try:
        for raw in sys.stdin.buffer:
            if not raw.strip():
                continue
            try:
                request = json.loads(raw)
                rid = request.get("id")
                op = request.get("op")
            except (ValueError, AttributeError):
                channel.send({"id": None, "ok": False, "kind": "internal", "error": "malformed request"})
                continue
            if op == "shutdown":
                break
            if session is None:
                channel.send({"id": rid, "ok": False, "kind": "input", "error": failure, "warnings": []})
                continue

            def progress(fraction, message="", _rid=rid):
                channel.send({"id": _rid, "progress": round(float(fraction), 4), "message": str(message)})

            reply = guarded(lambda: session.handle(op, request, progress))
            reply["id"] = rid
            channel.send(reply)
    finally:
        if session is not None:
            session.close()
    return 0
