"""What the scene-error tests share: the problems a default scene mapping gets after an edit,
and the edits."""

from __future__ import annotations

import pytest

from ancf_core.scene import SceneError, load_scene_mapping, parse_scene


def problems_of(edit, path=None) -> list[str]:
    """The problems of the scene mapping of ``path`` (default: the embedded scene) after
    ``edit(mapping)`` changed it."""
    mapping = load_scene_mapping(path)
    edit(mapping)
    with pytest.raises(SceneError) as info:
        parse_scene(mapping)
    return info.value.problems


def assert_reported(problems: list[str], *parts: str) -> None:
    """One of the problems contains every one of ``parts``."""
    assert any(all(p in problem for p in parts) for problem in problems), \
        f"no problem contains {parts!r}; got:\n" + "\n".join(problems)


def setter(table: str, key: str, value):
    def edit(m):
        m.setdefault(table, {})[key] = value
    return edit


def solver_setter(**values):
    def edit(m):
        m.setdefault("solver", {}).update(values)
    return edit


def deleter(table: str, *keys: str):
    def edit(m):
        for key in keys:
            m[table].pop(key, None)
    return edit
