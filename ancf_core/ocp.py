"""Public entry point ``ancf_core.ocp`` (README, docs/optimal_control.md): the OCP model as plain
CasADi symbols; the code lives in the control room, :mod:`ancf_core.control.ocp`, and this path
stays for users' scripts."""

from ancf_core.control.ocp import (  # noqa: F401
    OcpModel,
    elastic_modes,
    linearization,
    modal_projection,
    ocp_model,
    pin_inertia,
    rigid_rotation,
    stiffness,
)
from ancf_core.control.polar import PolarCoordinates  # noqa: F401
