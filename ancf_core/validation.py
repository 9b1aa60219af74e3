"""Validation of scene mappings: collect every problem, then raise one :class:`SceneError`.

As in FMPy's ``validation.py``, each check appends a message naming the key and the value (and the
closest valid spelling, :func:`difflib.get_close_matches`) to one list, reported by one exception.
:data:`SCHEMA` says which keys exist, their types, units and whether they are required; defaults
live on the dataclasses of :mod:`ancf_core.scene` and are passed in. Plain mappings only, no
casadi: a scene is checked before any model is built.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from ancf_core.outputs import INPUTS
from casadi_models.vocabulary import ELEMENT_NAMES as ELEMENTS
from casadi_models.vocabulary import FORMS as METHODS
from casadi_models.vocabulary import JOINT_KINDS, LAWS, LOAD_KINDS

JOINT_KEYS = {"pin": (), "clamp": (), "crank": ("center", "length", "speed", "ramp_time"),
              "slider": ("direction",)}
"""The keys each joint kind needs besides ``kind`` and ``at`` (and no other kind may have)."""
CRANK_TOLERANCE = 1e-9  # relative: the crank tip must be the node's reference position
NODE_NAMES = ("root", "tip")
ARRAY_TABLES = ("joints", "loads")
FMU_INPUTS = tuple(d.name for d in INPUTS)


class SceneError(ValueError):
    """A scene that cannot be simulated; ``str()`` lists every problem, one per line.

    ``problems`` holds one message per problem, each naming the key and the value; ``source``
    (optional) says where the scene came from, e.g. the file name.
    """

    def __init__(self, problems: Iterable[str], source: str | None = None) -> None:
        problems = list(problems)
        super().__init__(problems, source)
        self.problems = problems
        self.source = source

    SHOWN = 20
    """Problems printed at most; a 2 M-entry array once printed 2 M lines."""

    def __str__(self) -> str:
        head = [f"{self.source}:"] if self.source else []
        lines = [f"  - {p if len(p) <= 300 else p[:300] + ' ...'}" for p in self.problems[:self.SHOWN]]
        if len(self.problems) > self.SHOWN:
            lines.append(f"  ... and {len(self.problems) - self.SHOWN} more problems")
        return "\n".join(head + lines)


_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


def toml_value(value: Any, literal: bool = False) -> str:
    """Write a value as TOML: ``"shear"``, ``1.2``, ``true``, ``[5, 9]``.

    Floats are written with :func:`repr`, which reads back to the same float (and is valid TOML,
    ``inf`` and ``nan`` included). ``literal=True`` (for messages) quotes strings as ``'shear'``.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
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


def show_value(value: Any) -> str:
    """A value as messages show it: TOML, strings in single quotes (``'tip'``, ``13``)."""
    return toml_value(value, literal=True)


def type_phrase(value: Any) -> str:
    """Name the TOML type of a value with its article (``'a string'``, ``'an integer'``)."""
    for kind, phrase in ((bool, "a boolean"), (int, "an integer"), (float, "a float"),
                         (str, "a string"), (Mapping, "a table"), ((list, tuple), "an array")):
        if isinstance(value, kind):
            return phrase
    return f"a {type(value).__name__}"


def closest(word: Any, choices: Iterable[str]) -> str | None:
    """The choice closest to ``word`` (case-insensitive, :func:`difflib.get_close_matches`)."""
    if not isinstance(word, str):
        return None
    by_lower = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[close[0]] if close else None


def suggestion(word: Any, choices: Iterable[str], prefix: str = "") -> str:
    """``"; did you mean '<prefix>x'?"`` for the closest choice, or ``""`` when none is close."""
    match = closest(word, choices)
    return f"; did you mean '{prefix}{match}'?" if match else ""


# --- converters: return the normalised value or raise _Mismatch with the expected type ----------

class _Mismatch(Exception):
    """The value does not have the type the key needs; the argument says what was expected."""


def _float(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _Mismatch(f"expected a number, got {type_phrase(value)}")
    if not math.isfinite(value):
        raise _Mismatch("expected a finite number")
    return float(value)


def _int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        hint = f" (write {int(value)}, not {value!r})" if isinstance(value, float) \
            and value.is_integer() else ""
        raise _Mismatch(f"expected an integer, got {type_phrase(value)}{hint}")
    return value


def _str(value: Any) -> str:
    if not isinstance(value, str):
        raise _Mismatch(f"expected a string, got {type_phrase(value)}")
    return value


def _vec2(value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        got = f"{len(value)}" if isinstance(value, (list, tuple)) else type_phrase(value)
        raise _Mismatch(f"expected an array of two numbers, got {got}")
    return (_float(value[0]), _float(value[1]))


def _bool(value: Any) -> bool:
    if not isinstance(value, bool):
        raise _Mismatch(f"expected true or false, got {type_phrase(value)}")
    return value


def _node(value: Any) -> int | str:
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise _Mismatch(f"expected a node index (integer) or a node name ('root', 'tip'), "
                        f"got {type_phrase(value)}")
    return value


def _nodes(value: Any) -> tuple[int | str, ...]:
    if not isinstance(value, (list, tuple)):
        raise _Mismatch(f"expected an array of nodes, got {type_phrase(value)}")
    return tuple(_node(v) for v in value)


def _floats(value: Any) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)):
        raise _Mismatch(f"expected an array of numbers, got {type_phrase(value)}")
    return tuple(_float(v) for v in value)


def _names(value: Any) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)):
        raise _Mismatch(f"expected an array of names, got {type_phrase(value)}")
    return tuple(_str(v) for v in value)


def _inputs_rule(value: tuple[str, ...]) -> str | None:
    bad = [v for v in value if v not in FMU_INPUTS]
    if bad:
        return (f"unknown input(s) {bad!r}; inputs are {list(FMU_INPUTS)}"
                + suggestion(bad[0], FMU_INPUTS))
    if len(set(value)) != len(value):
        return "lists an input twice"
    return None


def _compiled(value: Any) -> bool | str:
    if isinstance(value, bool) or value == "auto":
        return value
    raise _Mismatch(f"expected 'auto', true or false, got {type_phrase(value)}")


def _load_value(value: Any) -> float | tuple[float, float]:
    if isinstance(value, (list, tuple)):
        return _vec2(value)
    try:
        return _float(value)
    except _Mismatch:
        raise _Mismatch("expected [Fx, Fy] (force, N) or one number M (moment, N m), "
                        f"got {type_phrase(value)}") from None


# --- range rules: return None when the value is fine, else what is wrong ------------------------

Rule = Callable[[Any], "str | None"]


def _rule(ok: Callable[[Any], bool], message: str) -> Rule:
    return lambda v: None if ok(v) else message


_positive = _rule(lambda v: v > 0, "must be > 0")
_non_negative = _rule(lambda v: v >= 0, "must be >= 0")
_non_empty = _rule(lambda v: bool(v.strip()), "must not be empty")
# Within 1e-6 of the bounds the plane-strain Lame constant lambda = E nu / ((1 + nu)(1 - 2 nu))
# exceeds 1e5 E: nu = 0.5 - 1e-16 ran for minutes on stiff volumetric modes (measured)
NU_MARGIN = 1e-6
_nu = _rule(lambda v: -1.0 + NU_MARGIN < v < 0.5 - NU_MARGIN,
            f"must lie in (-1, 0.5) (an isotropic solid), at least {NU_MARGIN:g} from both ends "
            "(nearer 0.5 the volumetric stiffness is more than 1e5 E)")
# Young's modulus above 1e15 Pa (1000 times diamond's) overflowed the strain energy's products:
# E = 1e200 .. 1e300 hung inside one IDAS call (measured); density above osmium's x 40
E_MAX, RHO_MAX = 1e15, 1e6
_modulus = _rule(lambda v: 0 < v <= E_MAX,
                 f"must lie in (0, {E_MAX:g}] Pa (1000 x diamond's; larger values overflow)")
_density = _rule(lambda v: 0 < v <= RHO_MAX, f"must lie in (0, {RHO_MAX:g}] kg/m^3")
_non_zero = _rule(lambda v: math.hypot(*v) > 0, "must not be the zero vector")


def _one_of(choices: tuple[str, ...], what: str) -> Rule:
    def rule(v: str) -> str | None:
        if v in choices:
            return None
        valid = ", ".join(repr(c) for c in choices)
        return f"unknown {what}; valid: {valid}{suggestion(v, choices)}"
    return rule


@dataclass(frozen=True)
class Key:
    """One schema key: type check and normalisation ``convert`` (ints become floats, arrays
    tuples), SI ``unit`` (``"-"`` if none), ``required`` (the section keys are checked as pairs
    instead) and range check ``rule`` of the converted value."""

    convert: Callable[[Any], Any]
    unit: str
    required: bool = False
    rule: Rule | None = None


SCHEMA: dict[str, dict[str, Key]] = {
    "scene": {"name": Key(_str, "-", rule=_non_empty), "description": Key(_str, "-")},
    "beam": {
        "length": Key(_float, "m", True, _positive),
        "width": Key(_float, "m", rule=_positive),
        "height": Key(_float, "m", rule=_positive),
        "area": Key(_float, "m^2", rule=_positive),
        "second_moment": Key(_float, "m^4", rule=_positive),
        "elements": Key(_int, "-", True, _rule(lambda v: v >= 1, "must be >= 1")),
        "element": Key(_str, "-", rule=_one_of(ELEMENTS, "element")),
        "angle": Key(_float, "rad"),
        "origin": Key(_vec2, "m"),
    },
    "material": {
        "E": Key(_float, "Pa", True, _modulus),
        "nu": Key(_float, "-", True, _nu),
        "rho": Key(_float, "kg/m^3", True, _density),
        "law": Key(_str, "-", rule=_one_of(LAWS, "law")),
        "damping": Key(_float, "s", rule=_non_negative),
    },
    "gravity": {"g": Key(_float, "m/s^2")},
    "joints": {
        "kind": Key(_str, "-", True, _one_of(JOINT_KINDS, "joint kind")),
        "at": Key(_node, "-", True),
        "center": Key(_vec2, "m"),
        "length": Key(_float, "m", rule=_positive),
        "speed": Key(_float, "rad/s"),
        "ramp_time": Key(_float, "s", rule=_positive),
        "direction": Key(_vec2, "-", rule=_non_zero),
    },
    "loads": {
        "kind": Key(_str, "-", True, _one_of(LOAD_KINDS, "load kind")),
        "at": Key(_node, "-", True),
        "value": Key(_load_value, "N or N m", True),
    },
    "solver": {
        "t_end": Key(_float, "s", rule=_positive),
        "dt_out": Key(_float, "s", rule=_positive),
        "rtol": Key(_float, "-", rule=_positive),
        "atol": Key(_float, "-", rule=_positive),
        "atol_v": Key(_float, "m/s", rule=_non_negative),
        "method": Key(_str, "-", rule=_one_of(METHODS, "method")),
        "baumgarte": Key(_float, "1/s", rule=_non_negative),
        "max_order": Key(_int, "-", rule=_rule(lambda v: 1 <= v <= 5, "must be in 1..5")),
        "compiled": Key(_compiled, "-"),
        "max_steps": Key(_int, "-", rule=_rule(lambda v: v >= 1, "must be >= 1")),
    },
    "outputs": {"ry_norm_at": Key(_floats, "m"), "midspan_deflection": Key(_bool, "-")},
    "fmu": {"inputs": Key(_names, "-", rule=_inputs_rule)},
}
"""Every table and key a scene file may contain (tables in file order)."""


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


RENAMED = {
    ("outputs", "ry_norm_nodes"): "'outputs.ry_norm_at' (arc lengths from the root, m: node i of "
                                  "n elements is at i * beam.length / n), so that any mesh works",
}
"""Keys of earlier versions and what replaced them."""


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
        except _Mismatch as exc:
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


# The checks across tables use SCHEMA and the vocabularies above: imported last, as a module, so
# that either module may be imported first.
from ancf_core import scene_checks  # noqa: E402
