"""The plugin's user-facing error (importable without numpy or posecore)."""


class UserError(Exception):
    """Something the user can fix; the message is shown as is."""
