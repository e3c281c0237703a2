"""The sim package's exceptions."""


class SimError(Exception):
    """Base of every error raised by ``sim``."""


class SurfaceError(SimError, ValueError):
    """A surface cannot be built as asked; the message names the field, its value and the remedy."""


class WorldError(SimError, ValueError):
    """An argument of ``build_world`` is out of range; the message names it and what is allowed."""
