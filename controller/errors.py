"""The controller package's exceptions."""


class ControllerError(Exception):
    """Base of every error raised by ``controller``."""


class ParameterError(ControllerError, ValueError):
    """A parameter is out of its allowed range; the message names it, its value and the range."""


class TareRefused(ControllerError):
    """Taring (bias capture) was asked for while the tool is in contact."""
