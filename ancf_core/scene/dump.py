"""Writing scenes: a :class:`ancf_core.scene.Scene` as a TOML-shaped mapping and as TOML text,
the inverse of :func:`ancf_core.scene.parse_scene`. Plain data, no casadi."""

from __future__ import annotations

from dataclasses import asdict, is_dataclass
from typing import Any

from ancf_core.scene.toml import toml_value

__all__ = ["scene_to_mapping", "dump_scene"]


def scene_to_mapping(scene) -> dict[str, Any]:
    """The scene (a :class:`ancf_core.scene.Scene`) as a plain TOML-shaped mapping (lists, not
    tuples); inverse of :func:`ancf_core.scene.parse_scene`. A beam given by area and second
    moment is written that way; a ``[solver]`` key left to ``solver.accuracy`` is left out."""
    tables = {name: _plain(getattr(scene, name)) for name in
              ("beam", "material", "gravity", "joints", "loads", "inputs", "solver", "outputs",
               "fmu")}
    by_inertia = scene.beam.area is not None or scene.beam.second_moment is not None
    drop = ("width", "height") if by_inertia else ("area", "second_moment")
    tables["beam"] = {k: v for k, v in tables["beam"].items() if k not in drop and v is not None}
    # a joint carries only the keys of its kind; the others are None and TOML has no null
    tables["joints"] = [{k: v for k, v in j.items() if v is not None} for j in tables["joints"]]
    # a key left to solver.accuracy is None: left out, it is chosen from the accuracy again
    tables["solver"] = {k: v for k, v in tables["solver"].items() if v is not None}
    return {"scene": {"name": scene.name, "description": scene.description}, **tables}


def _plain(value: Any) -> Any:
    """Dataclasses as dicts and tuples as lists: the shape :mod:`tomllib` returns."""
    if is_dataclass(value):
        value = asdict(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def dump_scene(scene) -> str:
    """The scene as TOML text, every key written out; ``parse_scene(tomllib.loads(text))``
    gives back an equal scene (floats are written with :func:`repr`, which round-trips)."""
    lines = ["# Scene written by ancf_core.scene.dump_scene; the keys are in docs/scenes.md."]
    for table, content in scene_to_mapping(scene).items():
        for item in content if isinstance(content, list) else [content]:
            header = f"[[{table}]]" if isinstance(content, list) else f"[{table}]"
            lines += ["", header, *(f"{k} = {toml_value(v)}" for k, v in item.items())]
    return "\n".join(lines) + "\n"

