"""The scene schema: which tables and keys a scene has, their types, units and ranges.

:data:`SCHEMA` maps each table to its keys (:class:`Key`: converter, SI unit, required, range
rule); the converters normalise a value or say what was expected; the rules say what is wrong
with a value in range terms. Defaults live on the dataclasses of :mod:`ancf_core.scene`. Plain
values only, no casadi.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ancf_core.scene.messages import suggestion, type_phrase
from ancf_core.scene.names import INPUT_NAMES, PIVOT_INPUTS
from casadi_models.vocabulary import ELEMENT_NAMES as ELEMENTS
from casadi_models.vocabulary import FORMS as METHODS
from casadi_models.vocabulary import INTEGRATORS, JOINT_KINDS, LAWS, LOAD_KINDS, NODE_NAMES

JOINT_KEYS = {"pin": (), "clamp": (), "crank": ("center", "length", "speed", "ramp_time"),
              "slider": ("direction",)}
"""The keys each joint kind needs besides ``kind`` and ``at`` (and no other kind may have)."""
INTEGRATOR_KEYS = {"max_order": ("ida",), "rho_inf": ("generalized_alpha",),
                   "step": ("bathe", "generalized_alpha")}
"""The ``[solver]`` keys only some integrators have, and which: the BDF order is IDA's, the
spectral radius at infinity generalized-alpha's, a fixed step the one-step integrators'."""
INTEGRATOR_DEFAULT = "ida"
"""The integrator the key checks take for a scene that leaves ``solver.integrator`` out: such a
scene may set IDA's keys (``max_order``), not a one-step integrator's. The scene keeps None and
the engine chooses (:func:`ancf_core.engine.accuracy.integrator_for`): IDA whenever the scene sets
one of IDA's tolerances or its order, else by the beam, the mesh and the FMU inputs."""
RHO_INF_DEFAULT = 0.6
"""generalized-alpha's spectral radius at infinity (-) when ``solver.rho_inf`` is left out: the
value of the peer measured in issue 30 (Exudyn's generalized-alpha)."""
CRANK_TOLERANCE = 1e-9  # relative: the crank tip must be the node's reference position
ARRAY_TABLES = ("joints", "loads", "inputs")
FMU_INPUTS = INPUT_NAMES


# --- converters: return the normalised value or raise Mismatch with the expected type ----------

class Mismatch(Exception):
    """The value does not have the type the key needs; the argument says what was expected."""


def _is_bool(value: Any) -> bool:
    """True and False, numpy's included: a boolean is never taken for a number."""
    return isinstance(value, bool) or type(value).__name__ in ("bool_", "bool")


def _float(value: Any) -> float:
    # numbers.Real, not (int, float): numpy's scalars (np.int64, np.float32) are numbers too
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise Mismatch(f"expected a number, got {type_phrase(value)}")
    if not math.isfinite(value):
        raise Mismatch("expected a finite number")
    return float(value)


def _int(value: Any) -> int:
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        hint = f" (write {int(value)}, not {value!r})" if isinstance(value, numbers.Real) \
            and not _is_bool(value) and math.isfinite(value) and float(value).is_integer() \
            else ""
        raise Mismatch(f"expected an integer, got {type_phrase(value)}{hint}")
    return int(value)


def _str(value: Any) -> str:
    if not isinstance(value, str):
        raise Mismatch(f"expected a string, got {type_phrase(value)}")
    return value


def _vec2(value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        got = f"{len(value)}" if isinstance(value, (list, tuple)) else type_phrase(value)
        raise Mismatch(f"expected an array of two numbers, got {got}")
    return (_float(value[0]), _float(value[1]))


def _bool(value: Any) -> bool:
    if not _is_bool(value):
        raise Mismatch(f"expected true or false, got {type_phrase(value)}")
    return bool(value)


def _node(value: Any) -> int | str:
    if _is_bool(value) or not isinstance(value, (numbers.Integral, str)):
        raise Mismatch(f"expected a node index (integer) or a node name ('root', 'tip'), "
                        f"got {type_phrase(value)}")
    return value if isinstance(value, str) else int(value)


def _floats(value: Any) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)):
        raise Mismatch(f"expected an array of numbers, got {type_phrase(value)}")
    return tuple(_float(v) for v in value)


def _names(value: Any) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)):
        raise Mismatch(f"expected an array of names, got {type_phrase(value)}")
    return tuple(_str(v) for v in value)


def _inputs_rule(value: tuple[str, ...]) -> str | None:
    bad = [v for v in value if v not in FMU_INPUTS]
    if bad:
        return (f"unknown input(s) {bad!r}; inputs are {list(FMU_INPUTS)}"
                + suggestion(bad[0], FMU_INPUTS))
    if len(set(value)) != len(value):
        return "lists an input twice"
    return None


SIGNAL_INPUTS = tuple(n for n in FMU_INPUTS if n not in PIVOT_INPUTS)
"""Inputs a scene may drive with a signal ([[inputs]]): the loads (a moving pivot's
acceleration needs its integrated motion, which the FMU's stepper keeps; not as a signal)."""


def _signal_name_rule(value: str) -> str | None:
    if value in SIGNAL_INPUTS:
        return None
    return (f"unknown input; signals drive {list(SIGNAL_INPUTS)}"
            + suggestion(value, SIGNAL_INPUTS))


def _compiled(value: Any) -> bool | str:
    if isinstance(value, bool) or value == "auto":
        return value
    raise Mismatch(f"expected 'auto', true or false, got {type_phrase(value)}")


def _load_value(value: Any) -> float | tuple[float, float]:
    if isinstance(value, (list, tuple)):
        return _vec2(value)
    try:
        return _float(value)
    except Mismatch:
        raise Mismatch("expected [Fx, Fy] (force, N) or one number M (moment, N m), "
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
    "inputs": {
        "name": Key(_str, "-", True, lambda v: _signal_name_rule(v)),
        "t": Key(_floats, "s", True),
        "value": Key(_floats, "units of the input", True),
    },
    "solver": {
        "t_end": Key(_float, "s", rule=_positive),
        "dt_out": Key(_float, "s", rule=_positive),
        "accuracy": Key(_float, "m", rule=_positive),
        "rtol": Key(_float, "-", rule=_positive),
        "atol": Key(_float, "-", rule=_positive),
        "atol_v": Key(_float, "m/s", rule=_non_negative),
        "method": Key(_str, "-", rule=_one_of(METHODS, "method")),
        "baumgarte": Key(_float, "1/s", rule=_non_negative),
        "max_order": Key(_int, "-", rule=_rule(lambda v: 1 <= v <= 5, "must be in 1..5")),
        "compiled": Key(_compiled, "-"),
        "max_steps": Key(_int, "-", rule=_rule(lambda v: v >= 1, "must be >= 1")),
        "integrator": Key(_str, "-", rule=_one_of(INTEGRATORS, "integrator")),
        "rho_inf": Key(_float, "-", rule=_rule(lambda v: 0.0 <= v <= 1.0, "must lie in [0, 1]")),
        "step": Key(_float, "s", rule=_positive),
    },
    "outputs": {"ry_norm_at": Key(_floats, "m"), "midspan_deflection": Key(_bool, "-")},
    "fmu": {"inputs": Key(_names, "-", rule=_inputs_rule)},
}
"""Every table and key a scene file may contain (tables in file order)."""


RENAMED = {
    ("outputs", "ry_norm_nodes"): "'outputs.ry_norm_at' (arc lengths from the root, m: node i of "
                                  "n elements is at i * beam.length / n), so that any mesh works",
}
"""Keys of earlier versions and what replaced them."""
