"""Public entry point ``ancf_core.ocp`` (README, docs/optimal_control.md): the OCP model as plain
CasADi symbols, the rest-to-rest slew as an open ``casadi.Opti`` (``slew_problem``) and the
interval map of a user's multiple shooting (``shooting_integrator``); the code
lives in the control room (:mod:`ancf_core.control.ocp`, :mod:`ancf_core.control.slew_problem`)
and this path stays for users' scripts."""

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
from ancf_core.control.shooting import SHOOTING_IPOPT, shooting_integrator  # noqa: F401
from ancf_core.control.slew_problem import SlewProblem, slew_problem  # noqa: F401
