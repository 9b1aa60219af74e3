"""Values written as TOML: the scene files ``ancf run`` writes (:func:`ancf_core.scene.dump_scene`)
and the values messages show."""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any


_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


def toml_value(value: Any, literal: bool = False) -> str:
    """Write a value as TOML: ``"shear"``, ``1.2``, ``true``, ``[5, 9]``.

    Floats are written with :func:`repr`, which reads back to the same float (and is valid TOML,
    ``inf`` and ``nan`` included). ``literal=True`` (for messages) quotes strings as ``'shear'``.
    """
    if isinstance(value, bool) or type(value).__name__ in ("bool_", "bool"):  # numpy's bool too
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):  # numpy's scalars as the numbers they are
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str) and literal:
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_ESCAPES.get(c, c if c.isprintable() else f"\\U{ord(c):08X}")
                             for c in value) + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v, literal) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {toml_value(v, literal)}" for k, v in value.items()) + "}"
    return repr(value)
