"""Dotted ``KEY=VALUE`` overrides of a raw scene mapping (the command line's ``--set``).

``beam.elements=6``, ``joints[0].kind=clamp``, ``loads[1].value=[0, -5]``: applied to the TOML
mapping before it is validated, so every problem is reported by :func:`ancf_core.scene.parse_scene`
with the others. This module does not import casadi.
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from ancf_core.scene.messages import SceneError, show_value, type_phrase
from ancf_core.scene.nesting import too_deep

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_-]*)(?:\[(\d+)\])?")


def apply_overrides(scene_mapping: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return a copy of a raw scene mapping with ``KEY=VALUE`` settings applied.

    ``KEY`` is dotted, with ``[i]`` (0-based) into the arrays of tables: ``beam.elements=6``,
    ``joints[0].kind=clamp``, ``loads[1].value=[0, -5]``. ``VALUE`` is read as a TOML value
    (integer, float, boolean, array, quoted string); anything that is not valid TOML is taken as
    a string, so ``beam.element=cable`` works without quotes. An index one past the end appends a
    table. Unknown keys are not rejected here: :func:`parse_scene` reports them with a suggestion.
    ``overrides`` may also be a mapping ``{"beam.elements": 6}`` of keys to Python values, which
    are taken as they are (a string stays a string). Raises :class:`SceneError` listing every
    malformed setting; ``TypeError`` when ``overrides`` is neither strings nor a mapping.
    """
    deep = too_deep(scene_mapping)
    if deep:  # copying it would recurse once per level
        raise SceneError([f"'{deep}': nested too deeply to be a scene"])
    result = copy.deepcopy(dict(scene_mapping))
    problems = []
    for text, key, value in _settings(overrides):
        path = _override_path(key)
        if path is None:
            problems.append(f"--set {text!r}: expected KEY=VALUE, e.g. beam.elements=6 or "
                            "joints[0].at=tip")
            continue
        if isinstance(value, _TooDeep) or too_deep(value):
            problems.append(f"--set {text[:60]!r}: the value of '{key}' is nested too deeply "
                            "(arrays or tables within each other hundreds of levels down)")
            continue
        wrong = _set_path(result, path, value, key)
        if wrong:
            problems.append(f"--set {text!r}: {wrong}")
    if problems:
        raise SceneError(problems)
    return result


class _TooDeep:
    """The value of a setting whose TOML recursed past Python's limit."""


def _settings(overrides: Any) -> list[tuple[str, str, Any]]:
    """(as shown, key, value) of each setting; TypeError names an item that is not one."""
    if isinstance(overrides, Mapping):
        bad = [k for k in overrides if not isinstance(k, str)]
        if bad:
            raise TypeError(f"overrides: key {bad[0]!r} is {type_phrase(bad[0])}; the keys are "
                            "dotted scene keys such as 'beam.elements'")
        return [(f"{k}={show_value(v)}", k.strip(), v) for k, v in overrides.items()]
    if isinstance(overrides, str):
        overrides = [overrides]
    try:
        items = list(overrides)
    except TypeError:
        raise TypeError(f"overrides = {overrides!r}: expected strings 'KEY=VALUE' (e.g. "
                        "['beam.elements=6']) or a mapping {'beam.elements': 6}") from None
    settings = []
    for i, text in enumerate(items):
        if not isinstance(text, str):
            raise TypeError(f"overrides[{i}] = {text!r}: expected a string 'KEY=VALUE' (e.g. "
                            f"'beam.elements=6'), got {type_phrase(text)}")
        key, sep, raw = text.partition("=")
        settings.append((text, key.strip() if sep else "", _toml_value(raw.strip())))
    return settings


def _override_path(key: str) -> list[str | int] | None:
    """``"joints[0].at"`` -> ``["joints", 0, "at"]``; None if the key is malformed."""
    matches = [_SEGMENT.fullmatch(segment) for segment in key.split(".")] if key else [None]
    if not all(matches):
        return None
    return [p if i == 0 else int(p) for m in matches for i, p in enumerate(m.groups())
            if p is not None]


def _toml_value(raw: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw}")["v"] if "\n" not in raw else raw
    except tomllib.TOMLDecodeError:
        return raw
    except RecursionError:  # tomllib recurses once per level: 3000 '[' exhaust the stack
        return _TooDeep()


def _set_path(node: Any, path: list[str | int], value: Any, key: str) -> str | None:
    """Set ``value`` at ``path``, creating tables and arrays on the way; return what went wrong."""
    for segment, after in zip(path, path[1:] + [None]):
        fresh = value if after is None else [] if isinstance(after, int) else {}
        if isinstance(node, list):
            if segment > len(node):
                return f"index [{segment}] skips entries (there are {len(node)}; the next is " \
                       f"[{len(node)}])"
            if segment == len(node):
                node.append(fresh)
            elif after is None:
                node[segment] = value
        elif after is None or segment not in node:
            node[segment] = fresh
        if after is not None:
            node = node[segment]
            if not isinstance(node, list if isinstance(after, int) else dict):
                return f"'{segment}' holds {type_phrase(node)}, so '{key}' cannot be set"
    return None
