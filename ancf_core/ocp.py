"""The model of a scene as plain CasADi objects for optimal-control scripts.

Nothing to unwrap: states, controls, the ODE right-hand side and named outputs are casadi MX
expressions and Functions of the same model ``ancf run`` integrates (the eliminated-constraint
form of :mod:`casadi_models.dae`, so an OCP carries no multipliers and its constraints hold at
position level by construction).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from casadi_models.dae import eliminated
from ancf_core.model import build_model


@dataclass(frozen=True)
class OcpModel:
    """ODE x' = f(x, u) of a scene, with named outputs.

    Attributes
    ----------
    x : casadi.MX
        States [q; w]: independent nodal coordinates (m, -) and their rates.
    u : casadi.MX
        Controls, in the order of ``controls`` (units of :data:`ancf_core.outputs.INPUTS`).
    controls : tuple of str
        Control names.
    ode : casadi.MX
        Right-hand side x' (expression of x and u).
    f : casadi.Function
        (x, u) -> x'.
    outputs : dict of str to casadi.MX
        Output expressions of x and u, by the names of the output table (``tip_x``, ``tip_y``,
        ``energy_kinetic``, ...) plus ``root_angle`` (rad, the root cross-section's angle).
    coordinates : casadi.Function
        (x, u) -> (e, v): all nodal coordinates and velocities.
    state : casadi.Function
        (e, v) -> x.
    x_rest : numpy.ndarray
        The scene's reference configuration at rest.
    model : SceneModel
        The full model it came from.
    """

    x: ca.MX
    u: ca.MX
    controls: tuple[str, ...]
    ode: ca.MX
    f: ca.Function
    outputs: dict
    coordinates: ca.Function
    state: ca.Function
    x_rest: np.ndarray
    model: object

    def output_function(self, names) -> ca.Function:
        """Function (x, u) -> the named outputs, one output each."""
        return ca.Function("outputs", [self.x, self.u], [self.outputs[n] for n in names],
                           ["x", "u"], list(names))


def ocp_model(scene, controls=("root_torque",)) -> OcpModel:
    """The ODE model of ``scene`` with ``controls`` as inputs, for an optimal-control problem.

    The joints must be linear with a constant Jacobian (pins, clamps, a moving pivot); they are
    eliminated, so the states are the free nodal coordinates. Example::

        m = ocp_model(load_scene("arm.toml"), controls=["root_torque"])
        x_next = m.x + h * m.f(m.x, m.u)     # any transcription, with plain casadi symbols
    """
    model = build_model(scene, inputs=tuple(controls))
    if model.has_pivot:
        raise ValueError(f"controls {tuple(controls)!r}: pivot inputs are not supported in an OCP")
    dae = eliminated(model.system)
    x, u, t = dae.x, dae.p, dae.t
    ode = ca.substitute(dae.ode, t, ca.MX(0.0))
    e, v = dae.coordinates(x, 0.0, u)
    lam = ca.MX(model.system.m, 1)
    if model.system.m:
        _, lam = model.system.accelerations_function()(e, v, 0.0, u)
    y = model.output_function(e, v, 0.0, u, lam)
    outputs = {name: y[i] for i, name in enumerate(model.output_names[1:])}
    outputs["root_angle"] = model.beam.section_angle(e, "root")
    x_rest = np.array(dae.state(model.beam.e0, np.zeros(model.beam.n))).ravel()
    coords = ca.Function("coordinates", [x, u], [e, v], ["x", "u"], ["e", "v"])
    return OcpModel(x, u, tuple(controls), ode, ca.Function("f", [x, u], [ode], ["x", "u"], ["ode"]),
                    outputs, coords, dae.state, x_rest, model)
