"""How deep a scene's values nest: found without recursion, so that a value thousands of levels
deep (a TOML header ``[a.a.a....]``, a ``--set`` of 3000 ``[``) is named, not a RecursionError
in whatever walks it next (copying, checking, printing). Plain values only."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

DEPTH_MAX = 16
"""Most levels of tables and arrays within a scene mapping: a scene has four (the scene, a
table or array of tables, a table in it, an array value); 16 leaves room for a mistake to reach
the checks, which then name it, while Python's recursion limit (1000) is far off."""


def too_deep(value: Any, limit: int = DEPTH_MAX) -> str | None:
    """The dotted path (first levels, then '...') of the first place in ``value`` nested more
    than ``limit`` levels deep (tables and arrays), or None when there is none."""
    stack: list[tuple[Any, list[str]]] = [(value, [])]
    while stack:
        node, path = stack.pop()
        if len(path) > limit:
            shown = ".".join(path[:6])
            return f"{shown}... ({limit}+ levels)"
        if isinstance(node, Mapping):
            stack.extend((v, path + [str(k)]) for k, v in node.items())
        elif isinstance(node, (list, tuple)):
            stack.extend((v, path + [f"[{i}]"]) for i, v in enumerate(node))
    return None
