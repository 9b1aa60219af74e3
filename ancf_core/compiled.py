"""What of a model runs as compiled C: the integrators' DAE (with its Jacobian) and the outputs.

Each is one library of :mod:`ancf_core.codecache`, keyed by the model's structure and its use,
generated and compiled on the first run of that structure and loaded on every later one.
"""

from __future__ import annotations

import logging
from typing import Callable

import casadi as ca

from casadi_models.dae import Dae
from ancf_core import codecache

log = logging.getLogger(__name__)
DAE_NAME = "ancf_dae"
OUTPUTS_NAME = "ancf_outputs"


def dae_function(name: str, d: dict) -> ca.Function:
    """A DAE dict as a Function of casadi.integrator's signature (t, x, z, p, u) -> (ode, alg,
    quad, zero), the form a compiled library exports."""
    empty = ca.MX(0, 1)
    args = [d["t"], d["x"], d.get("z", ca.MX.sym("z", 0, 1)), d["p"], ca.MX.sym("u", 0, 1)]
    return ca.Function(name, args, [d["ode"], d.get("alg", empty), empty, empty],
                       ca.dyn_in(), ca.dyn_out())


def dae_request(model, dae: Dae, role: str, make: Callable[[Dae], dict]) -> codecache.Request:
    """The library request of the DAE ``make(dae)`` of ``model`` for one use ``role``
    ("chunk", "step"), keyed by the model, the role, the form and the Baumgarte rate (1/s)."""
    baumgarte = model.scene.solver.baumgarte if dae.form == "index1" else 0.0  # others ignore it
    key = codecache.model_key(model, f"{role}-{dae.form}", float(baumgarte))
    return codecache.Request(key, (DAE_NAME,), lambda: [dae_function(DAE_NAME, make(dae))],
                             with_jacobian=(DAE_NAME,))


def outputs_request(model) -> codecache.Request:
    """The library request of :func:`state_outputs`."""
    return codecache.Request(codecache.model_key(model, "outputs"), (OUTPUTS_NAME,),
                             lambda: [state_outputs(model)])


def compiled_dae(model, dae: Dae, role: str, make: Callable[[Dae], dict]) -> ca.Function:
    """The DAE ``make(dae)`` of ``model`` from its compiled library (built on the first call).

    Raises :class:`ancf_core.codecache.CompileError`.
    """
    request = dae_request(model, dae, role, make)
    f = codecache.load(request)[0][DAE_NAME]
    if f.size1_in(1) != dae.x.numel() or f.size1_in(2) != dae.z.numel():
        raise codecache.CompileError(  # a foreign library under this key: never integrate it
            f"library of key {request.key} does not match the model: x {f.size1_in(1)} against "
            f"{dae.x.numel()}, z {f.size1_in(2)} against {dae.z.numel()}")
    return f


def prepare(*requests: codecache.Request, compiled: bool | str = "auto") -> None:
    """Compile the missing libraries of ``requests`` side by side (one compiler per library),
    so a first run waits for the slowest, not for their sum. Failures are left to the loads."""
    if codecache.use_compiled(compiled):
        try:
            codecache.ensure(*requests)
        except codecache.CompileError:
            pass  # reported by the load that needs the library, with the fallback policy


def resolve_dae(model, dae: Dae, role: str, make: Callable[[Dae], dict],
                compiled: bool | str) -> ca.Function | None:
    """The compiled DAE when ``compiled`` (True, False or "auto") asks for it, else None.

    With "auto" a compiler failure falls back to the interpreted model with a warning; with True
    it raises :class:`ancf_core.codecache.CompileError`.
    """
    if not codecache.use_compiled(compiled):
        return None
    try:
        return compiled_dae(model, dae, role, make)
    except codecache.CompileError as err:
        if compiled is True:
            raise
        log.warning("compiled model code unavailable, running interpreted: %s", err)
        return None


def state_outputs(model) -> ca.Function:
    """(e, v, t, u) -> y: the outputs after ``time``, the multipliers of the exact KKT system."""
    s = model.system
    lam = s.multipliers_function()(s.e, s.v, s.t, s.u)
    y = model.output_function(s.e, s.v, s.t, s.u, lam)
    return ca.Function(OUTPUTS_NAME, [s.e, s.v, s.t, s.u], [y], ["e", "v", "t", "u"], ["y"])


def outputs_function(model, compiled: bool | str) -> ca.Function:
    """:func:`state_outputs`, from its compiled library when ``compiled`` asks for it."""
    if codecache.use_compiled(compiled):
        try:
            return codecache.load(outputs_request(model))[0][OUTPUTS_NAME]
        except codecache.CompileError as err:
            if compiled is True:
                raise
            log.warning("compiled outputs unavailable, evaluating interpreted: %s", err)
    return state_outputs(model)
