"""Validation of scene mappings: collect every problem, then raise one :class:`SceneError`.

As in FMPy's ``validation.py``, each check appends a message naming the key and the value (and the
closest valid spelling, :func:`difflib.get_close_matches`) to one list, reported by one exception.
The keys, types, units and ranges are :data:`ancf_core.scene.schema.SCHEMA`; the checks across
tables are :mod:`ancf_core.scene.checks`; defaults live on the dataclasses of
:mod:`ancf_core.scene.spec` and are passed in. Plain mappings only, no casadi: a scene is checked
before any model is built.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ancf_core.scene import checks as scene_checks
from ancf_core.scene.messages import SceneError, closest, show_value, suggestion, type_phrase
from ancf_core.scene.nesting import too_deep
from ancf_core.scene.schema import ARRAY_TABLES, RENAMED, SCHEMA, Mismatch

__all__ = ["SceneError", "check_mapping"]


# --- the checks ---------------------------------------------------------------------------------

def check_mapping(mapping: Any, defaults: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Check a raw scene mapping (as from TOML); return it normalised, defaults filled in.

    ``defaults`` gives, per table, the default of every optional key (from the dataclasses of
    :mod:`ancf_core.scene`). The result is ``{table: {key: value}}``, with ``joints`` and ``loads``
    as lists of such dicts, numbers as float/int and arrays as tuples. Raises :class:`SceneError`
    with every problem found, if there is any.
    """
    if not isinstance(mapping, Mapping):
        raise SceneError([f"a scene must be a table of tables, got {type_phrase(mapping)}"])
    deep = too_deep(mapping)
    if deep:  # the checks and their messages walk values recursively
        raise SceneError([f"'{deep}': nested too deeply to be a scene (a scene has tables of "
                          "keys, arrays of tables and arrays of numbers)"])
    problems: list[str] = []
    _unknown_tables(mapping, problems)
    clean: dict[str, Any] = {}
    for table in SCHEMA:
        raw = mapping.get(table)
        if table in ARRAY_TABLES:
            clean[table] = _array_table(table, raw, problems)
        else:
            clean[table] = _table(table, raw, defaults.get(table, {}), problems)
    _section(mapping.get("beam"), problems)
    scene_checks.cross_checks(clean, problems)
    if problems:
        raise SceneError(problems)
    return clean


def _unknown_tables(mapping: Mapping[str, Any], problems: list[str]) -> None:
    dotted = {key: f"{table}.{key}" for table, keys in SCHEMA.items() for key in keys}
    for name, value in mapping.items():
        if name in SCHEMA:
            continue
        if isinstance(value, (Mapping, list)):
            match = closest(name, SCHEMA)
            hint = f"; did you mean [{match}]?" if match else f"; valid: {', '.join(SCHEMA)}"
            problems.append(f"unknown table [{name}]{hint}")
        else:
            match = closest(name, dotted)
            hint = f"; did you mean '{dotted[match]}'?" if match else ""
            problems.append(f"unknown top-level key '{name}' = {show_value(value)}{hint} "
                            "(keys belong in a table such as [beam])")


def _unknown_key(where: str, table: str, key: str, value: Any) -> str:
    if (table, key) in RENAMED:
        return f"'{where}.{key}' = {show_value(value)} is replaced by {RENAMED[table, key]}"
    hint = suggestion(key, SCHEMA[table], prefix=f"{where}.")
    others = [t for t, keys in SCHEMA.items() if t != table and key in keys]
    if not hint:
        hint = f"; did you mean '{others[0]}.{key}'?" if others else \
            f"; valid keys in [{table}]: {', '.join(SCHEMA[table])}"
    return f"unknown key '{where}.{key}' = {show_value(value)}{hint}"


def _keys(where: str, table: str, raw: Mapping[str, Any], problems: list[str]) -> dict[str, Any]:
    """Convert and range-check the keys of one table; bad values are reported and left out."""
    clean: dict[str, Any] = {}
    for key, value in raw.items():
        spec = SCHEMA[table].get(key)
        if spec is None:
            problems.append(_unknown_key(where, table, key, value))
            continue
        try:
            converted = spec.convert(value)
        except Mismatch as exc:
            problems.append(f"{where}.{key} = {show_value(value)}: {exc}")
            continue
        wrong = spec.rule(converted) if spec.rule else None
        if wrong:
            problems.append(f"{where}.{key} = {show_value(value)}: {wrong}")
        else:
            clean[key] = converted
    for key, spec in SCHEMA[table].items():
        if spec.required and key not in raw:
            unit = f" ({spec.unit})" if spec.unit != "-" else ""
            problems.append(f"missing required key '{where}.{key}'{unit}")
    return clean


def _table(table: str, raw: Any, defaults: Mapping[str, Any], problems: list[str]) -> dict:
    if raw is None:
        raw = {}
    elif not isinstance(raw, Mapping):
        what = "an array of tables ([[...]])" if isinstance(raw, list) else type_phrase(raw)
        problems.append(f"{table} = {show_value(raw)}: expected a table [{table}], got {what}")
        raw = {}
    return {**defaults, **_keys(table, table, raw, problems)}


def _array_table(table: str, raw: Any, problems: list[str]) -> list[dict[str, Any]]:
    if raw is None:
        return []
    if not isinstance(raw, list):
        problems.append(f"{table} = {show_value(raw)}: expected an array of tables [[{table}]], "
                        f"got {type_phrase(raw)} (write [[{table}]], not [{table}])")
        return []
    items = []
    for i, item in enumerate(raw):
        if isinstance(item, Mapping):
            items.append(_keys(f"{table}[{i}]", table, item, problems))
        else:
            problems.append(f"{table}[{i}] = {show_value(item)}: expected a table, "
                            f"got {type_phrase(item)}")
            items.append({})
    return items


def _section(raw: Any, problems: list[str]) -> None:
    """The cross-section is width + height or area + second_moment, never a mix."""
    raw = raw if isinstance(raw, Mapping) else {}
    given = {k: raw[k] for k in ("width", "height", "area", "second_moment") if k in raw}
    got = ", ".join(f"'beam.{k}' = {show_value(v)}" for k, v in given.items())
    pairs = [p for p in (("width", "height"), ("area", "second_moment")) if given.keys() & set(p)]
    if len(pairs) == 2:
        problems.append(f"beam: give either width and height or area and second_moment, "
                        f"not both (got {got})")
    elif pairs and len(given) == 1:
        other = next(k for k in pairs[0] if k not in given)
        problems.append(f"missing required key 'beam.{other}' ({got} is given; "
                        "the section needs both)")
    elif not pairs:
        problems.append("missing required keys 'beam.width' and 'beam.height' (m), "
                        "or 'beam.area' (m^2) and 'beam.second_moment' (m^4)")

