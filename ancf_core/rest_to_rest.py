"""Public entry point ``ancf_core.rest_to_rest.rest_to_rest`` (README, docs/optimal_control.md):
the code lives in the control room, :mod:`ancf_core.control.rest_to_rest`; this path stays for
users' scripts."""

from ancf_core.control.resimulation import (  # noqa: F401
    residual_vibration,
    resimulate,
    tip_deviation,
)
from ancf_core.control.rest_to_rest import RestToRest, rest_to_rest  # noqa: F401
