"""The runtime parameters a run can be differentiated by, as scene keys: which they are, their
values, units and scales, and the results columns of their sensitivities
(:mod:`ancf_core.studies.sensitivities`, :mod:`ancf_core.studies.identify`). No model is built.
"""

from __future__ import annotations

import numpy as np

from ancf_core.model.parameters import NUMBER, parameter_table
from ancf_core.scene.messages import SceneError, suggestion

DAMPING_KEY = "material.damping"
# The damping term exists in a model only when the scene's damping is > 0 (its presence shapes
# the code, parameters.py); a model asked for d/d damping at 0 is built with the term and this
# placeholder, which u then replaces by the actual value (0 multiplies the term out exactly)
DAMPING_PLACEHOLDER = 1.0  # s


def sensitivity_keys(scene) -> tuple[str, ...]:
    """The scene keys a run of ``scene`` can be differentiated by: the numbers of its parameter
    table, and ``material.damping`` even when the scene's damping is 0 (no model is built)."""
    keys = [p.key for p in parameter_table(scene, ()) if p.kind == NUMBER]
    if DAMPING_KEY not in keys:
        keys.insert(2, DAMPING_KEY)
    return tuple(keys)


def check_keys(scene, keys, option: str = "sensitivities") -> tuple[str, ...]:
    """``keys`` as a tuple when each is a runtime parameter of ``scene`` (once); else SceneError
    naming every bad key (``option`` is what the caller calls them, e.g. ``--sensitivity``) and
    listing the valid ones. No model is built."""
    if isinstance(keys, str):
        keys = (keys,)
    keys = tuple(keys)
    valid = sensitivity_keys(scene)
    problems = []
    for key in keys:
        if key not in valid:
            problems.append(f"{option} {key!r}: not a runtime parameter of this scene"
                            f"{suggestion(key, valid)}; the valid keys are {', '.join(valid)}")
    for key in sorted({k for k in keys if keys.count(k) > 1}):
        problems.append(f"{option} {key!r}: given {keys.count(key)} times")
    if not keys:
        problems.append(f"{option}: no key given; the valid keys are {', '.join(valid)}")
    integrator = scene.solver.integrator
    if integrator not in (None, "ida"):  # never run the user's one-step choice silently as IDAS
        problems.append(f"solver.integrator = {integrator!r}: {option} are IDAS forward "
                        f"sensitivities (SUNDIALS' BDF through CasADi), which the one-step "
                        f"integrators do not provide; leave solver.integrator out or set 'ida'")
    if problems:
        raise SceneError(problems)
    return keys


def column_name(output: str, key: str) -> str:
    """The results column of d output / d key: ``d_tip_x__d_material.E``."""
    return f"d_{output}__d_{key}"


def parameter_units(scene) -> dict[str, str]:
    """Scene key -> SI unit of every differentiable parameter."""
    units = {p.key: p.unit for p in parameter_table(scene, ()) if p.kind == NUMBER}
    units.setdefault(DAMPING_KEY, "s")
    return units


def parameter_values(scene, keys) -> np.ndarray:
    """The scene's values of ``keys`` (SI units)."""
    table = {p.key: p.default for p in parameter_table(scene, ())}
    return np.array([table.get(k, 0.0) if k != DAMPING_KEY else scene.material.damping
                     for k in keys], float)


ZERO_SCALES = {DAMPING_KEY: 1e-4}
"""The scale (SI) by which a parameter is differentiated where its value is 0, else 1: the
damping's (s). At 1 s, d/d damping at 0 failed IDACalcIC's line search (the augmented Newton
matrix's second-order terms then hold E times the damping Jacobian over a 1 s time constant);
1e-4 s is a small damping of this model's cross-section modes (measured: ok)."""


def parameter_scales(keys, values) -> np.ndarray:
    """The scales of :func:`parameter_values`: |value|, or :data:`ZERO_SCALES` (default 1) at 0."""
    values = np.asarray(values, float)
    zero = np.array([ZERO_SCALES.get(k, 1.0) for k in keys])
    return np.where(values != 0, np.abs(values), zero)
