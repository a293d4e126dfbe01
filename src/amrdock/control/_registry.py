"""One registry shape for every control plugin seam (path followers, docking controllers)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from amrdock.control.errors import ControlError

__all__ = ["PluginRegistry", "PluginSpec"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class PluginSpec(Generic[T]):
    """A registered plugin: its ``kind`` (for messages), parameter dataclass and ``factory(params)``."""

    kind: str
    name: str
    params_type: type
    factory: Callable[[object], T]

    def create(self, params: object | None = None) -> T:
        """Build the plugin with ``params`` (``None``: the parameter dataclass's defaults)."""
        p = self.params_type() if params is None else params
        if not isinstance(p, self.params_type):
            raise ControlError(
                f"{self.kind} {self.name!r} takes {self.params_type.__name__} (got {type(p).__name__})"
            )
        return self.factory(p)


class PluginRegistry(Generic[T]):
    """Named plugins of one ``kind``; refuses duplicate names."""

    kind = "plugin"

    def __init__(self) -> None:
        self._specs: dict[str, PluginSpec[T]] = {}

    def register(self, name: str, params_type: type, factory: Callable[[object], T]) -> None:
        if name in self._specs:
            raise ControlError(f"{self.kind} {name!r} is already registered")
        self._specs[name] = PluginSpec(self.kind, name, params_type, factory)

    def spec(self, name: str) -> PluginSpec[T]:
        if name not in self._specs:
            known = ", ".join(self._specs)
            raise ControlError(f"no {self.kind} {name!r} (known: {known})")
        return self._specs[name]

    def create(self, name: str, params: object | None = None) -> T:
        """Build the plugin ``name`` with its ``params`` (``None``: defaults)."""
        return self.spec(name).create(params)

    def names(self) -> tuple[str, ...]:
        return tuple(self._specs)

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def __iter__(self) -> Iterator[str]:
        return iter(self._specs)
