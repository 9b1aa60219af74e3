"""The outputs of a model as compiled C, and compiling libraries side by side. (The engine's
library, the implicit DAE with the IDA driver, is requested by :mod:`ancf_core.engine.stepper`.)

Each is one library of :mod:`ancf_core.engine.codecache`, keyed by the model's structure and
its use, generated and compiled on the first run of that structure and loaded on every later
one.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterable

import casadi as ca

from ancf_core.engine import codecache

log = logging.getLogger(__name__)
OUTPUTS_NAME = "ancf_outputs"


def outputs_request(model) -> codecache.Request:
    """The library request of :func:`state_outputs`."""
    return codecache.Request(codecache.model_key(model, "outputs"), (OUTPUTS_NAME,),
                             lambda: [state_outputs(model)])


def prepare(*requests: codecache.Request, compiled: bool | str = "auto") -> None:
    """Compile the missing libraries of ``requests`` side by side (one compiler per library),
    so a first run waits for the slowest, not for their sum. Failures are left to the loads,
    but for an unusable ``$ANCF_CACHE_DIR`` (:class:`codecache.CacheFolderError`): an error
    before anything is built."""
    if codecache.use_compiled(compiled):
        try:
            codecache.ensure(*requests)
        except codecache.CacheFolderError:
            raise
        except codecache.CompileError:
            pass  # reported by the load that needs the library, with the fallback policy


def state_outputs(model) -> ca.Function:
    """(e, v, t, u) -> y: the outputs after ``time``, the multipliers of the exact KKT system."""
    s = model.system
    lam = s.multipliers_function()(s.e, s.v, s.t, s.u)
    y = model.output_function(s.e, s.v, s.t, s.u, lam)
    return ca.Function(OUTPUTS_NAME, [s.e, s.v, s.t, s.u], [y], ["e", "v", "t", "u"], ["y"])


def outputs_function(model, compiled: bool | str,
                     shipped: Iterable[Path] = ()) -> ca.Function:
    """:func:`state_outputs`, from its compiled library (in the ``shipped`` folders or the
    cache, :func:`codecache.load`) when ``compiled`` asks for it (with "auto", interpreted with
    a warning when the library is unavailable; an unusable ``$ANCF_CACHE_DIR`` is an error
    either way, :class:`codecache.CacheFolderError`)."""
    if codecache.use_compiled(compiled):
        try:
            return codecache.load(outputs_request(model), shipped=shipped)[0][OUTPUTS_NAME]
        except codecache.CompileError as err:
            if compiled is True or isinstance(err, codecache.CacheFolderError):
                raise
            log.warning("compiled outputs unavailable, evaluating interpreted: %s", err)
    return state_outputs(model)
