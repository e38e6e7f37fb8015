"""Errors and warnings that reach the user.

A :class:`PosecoreError` is bad input: the CLI prints its message as one line
``posecore: error: <message>`` and exits with status 2.  Anything else is a bug.
"""


class PosecoreError(Exception):
    """Bad input or impossible geometry; the message is shown to the user as is."""


class PosecoreWarning(UserWarning):
    """Something worked but the result may surprise (e.g. a cage folded over itself)."""


def one_line(exc: BaseException) -> str:
    """The first line of an exception's message (its type's name when it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def describe(exc: BaseException) -> tuple[int, str]:
    """What a user is told about ``exc``: an exit status and one line, the same in the CLI and the
    adapters (:func:`posecore.service.worker.guarded`).

    Bad input (:class:`PosecoreError`) and running out of memory are status 2; anything else is
    a bug, status 1, reported as ``internal error: <type>: <message>``.
    """
    if isinstance(exc, PosecoreError):
        return 2, one_line(exc)
    if isinstance(exc, MemoryError):
        return 2, "out of memory (try a smaller image or part)"
    return 1, f"internal error: {type(exc).__name__}: {one_line(exc)}"
