"""Context-manager mixin shared by backend objects."""

from __future__ import annotations

from types import TracebackType
from typing import Self


class ContextLifecycle:
    """Adds ``with`` support on top of ``connect`` / ``disconnect``."""

    def connect(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def disconnect(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.disconnect()
