"""Reading scenes: TOML file -> raw mapping -> overrides -> validated :class:`Scene`. The
pipeline's first stage::

    mapping = load_scene_mapping(path)                  # raw TOML; None = embedded pendulum
    mapping = apply_overrides(mapping, ["beam.elements=6"])
    scene = parse_scene(mapping, name="pendulum")       # every problem -> one SceneError

or ``load_scene(path, overrides=[...])`` for all three. Plain data, no casadi.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from os import PathLike
from pathlib import Path
from typing import Any

from ancf_core.scene.messages import SceneError
from ancf_core.scene.nesting import too_deep
from ancf_core.scene.overrides import apply_overrides
from ancf_core.scene.spec import (TABLE_SPECS, BeamSpec, InputSignal, JointSpec, LoadSpec, Scene,
                                  equivalent_rectangle, scene_defaults)
from ancf_core.scene.validation import check_mapping

__all__ = ["DEFAULT_SCENE", "parse_scene", "load_scene_mapping", "load_scene", "default_scene",
           "apply_overrides"]

DEFAULT_SCENE = "pendulum"
"""Stem of the embedded scene file ``ancf_core/scene/scenes/pendulum.toml``, read when no path
is given."""


def parse_scene(mapping: Mapping[str, Any], name: str = "scene") -> Scene:
    """Validate a scene mapping (as :mod:`tomllib` returns it) and build the :class:`Scene`.

    ``name`` is used when the mapping has no ``scene.name``. Raises :class:`SceneError` listing
    every problem. The tables and keys are in ``docs/scenes.md``.
    """
    clean = check_mapping(mapping, scene_defaults(name))
    beam = dict(clean["beam"])
    if "area" in beam:
        beam["width"], beam["height"] = equivalent_rectangle(beam["area"], beam["second_moment"])
    specs = {table: spec(**clean[table]) for table, spec in TABLE_SPECS.items()
             if spec is not BeamSpec}
    # checked above: the scene is built from the checked mapping and not checked again
    return Scene(**clean["scene"], beam=BeamSpec(**beam), **specs,
                 joints=tuple(JointSpec(**joint) for joint in clean["joints"]),
                 loads=tuple(LoadSpec(**load) for load in clean["loads"]),
                 inputs=tuple(InputSignal(**signal) for signal in clean["inputs"]),
                 _checked=True)


def load_scene_mapping(path: str | PathLike[str] | None = None) -> dict[str, Any]:
    """Read a scene file as a raw mapping (not validated); ``None`` reads the embedded pendulum.

    Raises :class:`SceneError` if the file cannot be read or is not valid TOML.
    """
    file = resources.files("ancf_core.scene") / "scenes" / f"{DEFAULT_SCENE}.toml" \
        if path is None else Path(path)
    try:
        text = file.read_text(encoding="utf-8-sig")  # a byte-order mark is accepted
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError([f"cannot read the scene file: {exc}"], _source(path)) from None
    if not text.strip():
        raise SceneError(["the file is empty: a scene needs at least [beam] and [material] "
                          "(docs/scenes.md)"], _source(path))
    try:
        mapping = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError([f"not valid TOML: {exc}"], _source(path)) from None
    except RecursionError:
        raise SceneError(["nested too deeply to be a scene (arrays or tables within each other "
                          "hundreds of levels down)"], _source(path)) from None
    deep = too_deep(mapping)  # a header [a.a.a...] parses flat but nests as deep as it is long
    if deep:
        raise SceneError([f"table [{deep}]: nested too deeply to be a scene (a scene has "
                          "tables of keys, arrays of tables and arrays of numbers)"],
                         _source(path))
    return mapping


def _source(path: str | PathLike[str] | None) -> str:
    return f"embedded scene '{DEFAULT_SCENE}'" if path is None else str(path)


def load_scene(path: str | PathLike[str] | None = None, *,
               overrides: Iterable[str] = ()) -> Scene:
    """Read, override and validate a scene file; ``None`` is the embedded pendulum.

    Parameters
    ----------
    path : path-like or None
        A TOML scene file. Its stem names the scene unless ``scene.name`` is set.
    overrides : iterable of str
        ``"table.key=value"`` settings applied before validation (see :func:`apply_overrides`).

    Raises
    ------
    SceneError
        Listing every problem, with the file name in its first line.
    """
    mapping = load_scene_mapping(path)
    name = DEFAULT_SCENE if path is None else Path(path).stem
    try:
        return parse_scene(apply_overrides(mapping, overrides), name=name)
    except SceneError as exc:
        raise SceneError(exc.problems, _source(path)) from None


def default_scene() -> Scene:
    """The embedded default scene: the paper's free-falling flexible pendulum (section 6)."""
    return load_scene(None)
