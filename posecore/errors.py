"""Errors and warnings that reach the user.

A :class:`PosecoreError` is bad input: the CLI prints its message as one line
``posecore: error: <message>`` and exits with status 2.  Anything else is a bug.
"""


class PosecoreError(Exception):
    """Bad input or impossible geometry; the message is shown to the user as is."""


class PosecoreWarning(UserWarning):
    """Something worked but the result may surprise (e.g. a cage folded over itself)."""
