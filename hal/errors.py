"""Typed errors raised by hardware backends; SDK errors are chained with ``raise ... from e``."""

from __future__ import annotations


class BackendError(Exception):
    """Base class of every error a backend raises."""


class NotConnectedError(BackendError):
    """The backend was used before ``connect()`` or after ``disconnect()``."""


class CommandRejectedError(BackendError):
    """The robot refused a command; ``status`` is the robot's own status text."""

    def __init__(self, message: str, status: str = "") -> None:
        super().__init__(f"{message} (status: {status})" if status else message)
        self.status = status


class StaleDataError(BackendError):
    """State or sensor data is older than allowed."""


class SafetyStopError(BackendError):
    """A safety mechanism (watchdog, E-Stop, lease loss, fall) stopped the robot."""

    def __init__(self, message: str, reason: str = "") -> None:
        super().__init__(message)
        self.reason = reason or message


class UnknownBackendError(BackendError):
    """``open_backend`` was asked for a name that is not registered."""
