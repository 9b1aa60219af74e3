"""Public entry point ``ancf_core.rest_to_rest.rest_to_rest`` (README, docs/optimal_control.md):
the code lives in the control room, :mod:`ancf_core.control.rest_to_rest`; this path stays for
users' scripts."""

from ancf_core.control.rest_to_rest import (  # noqa: F401
    RestToRest,
    residual_vibration,
    resimulate,
    rest_to_rest,
    tip_deviation,
)
