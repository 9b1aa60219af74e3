"""A cache owned by one object: what is built once per mechanical system (its DAE forms, KKT
Functions, partition) lives in a :class:`Memo` held as a field, not in the frozen dataclass's
``__dict__`` and not in the process: it goes when its system goes."""

from __future__ import annotations

from typing import Any, Callable, Hashable


class Memo:
    """Values built on first request, by key. Not a description: it compares equal to every
    other Memo, so that it never changes whether two systems are equal."""

    __slots__ = ("_values",)

    def __init__(self) -> None:
        self._values: dict[Hashable, Any] = {}

    def get(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """The value under ``key``, ``build()`` on the first request."""
        try:
            return self._values[key]
        except KeyError:
            value = self._values[key] = build()
            return value

    def __eq__(self, other) -> bool:
        return isinstance(other, Memo)

    __hash__ = None  # a mutable holder

    def __repr__(self) -> str:
        return f"Memo({len(self._values)} built)"
