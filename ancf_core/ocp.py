"""The model of a scene as plain CasADi objects for optimal-control scripts.

Nothing to unwrap: states, controls, the ODE right-hand side and named outputs are casadi MX
expressions and Functions of the same model ``ancf run`` integrates (the eliminated-constraint
form of :mod:`casadi_models.dae`, so an OCP carries no multipliers and its constraints hold at
position level by construction).

Helpers for rest-to-rest problems of a pinned beam: :func:`rigid_rotation` (the stress-free rest
state turned about the root), :func:`pin_inertia` (the rigid-body inertia about the root),
:func:`elastic_modes` (linear modes about a rest state, for terminal conditions on the modes a
control grid resolves) and :class:`PolarCoordinates` (the free nodal vectors as magnitude and
angle, a parametrisation for Newton-type solvers, see ``docs/optimal_control.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

from casadi_models.dae import eliminated
from ancf_core.model import build_model


@dataclass(frozen=True)
class OcpModel:
    """ODE x' = f(x, u) of a scene, with named outputs.

    Attributes
    ----------
    x : casadi.MX
        States [q; w]: independent nodal coordinates (m, -) and their rates, one symbol.
    u : casadi.MX
        Controls, in the order of ``controls`` (units of :data:`ancf_core.outputs.INPUTS`).
    controls : tuple of str
        Control names.
    ode : casadi.MX
        Right-hand side x' (expression of x, u and p).
    f : casadi.Function
        (x, u) -> x', or (x, u, p) -> x' when the model has symbolic parameters.
    q, w : casadi.MX
        The same states as two symbols of their own (for tools that register states one by one).
    qdot, wdot : casadi.MX
        x' split, as expressions of q, w, u and p.
    p : casadi.MX
        Symbolic parameters, in the order of ``parameters`` (empty when none were asked for).
    parameters : tuple of str
        Their scene keys (``material.E``, ``material.damping``, ``gravity.g``, load values).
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
    q: ca.MX = None
    w: ca.MX = None
    qdot: ca.MX = None
    wdot: ca.MX = None
    p: ca.MX = None
    parameters: tuple[str, ...] = ()

    def output_function(self, names) -> ca.Function:
        """Function (x, u) -> the named outputs, one output each."""
        args, labels = [self.x, self.u], ["x", "u"]
        if self.parameters:
            args, labels = args + [self.p], labels + ["p"]
        return ca.Function("outputs", args, [self.outputs[n] for n in names], labels, list(names))


def ocp_model(scene, controls=("root_torque",), parameters=()) -> OcpModel:
    """The ODE model of ``scene`` with ``controls`` as inputs, for an optimal-control problem.

    The joints must be linear with a constant Jacobian (pins, clamps, a moving pivot); they are
    eliminated, so the states are the free nodal coordinates. ``parameters`` names scene keys of
    the parameter table (:mod:`ancf_core.parameters`: ``material.E``, ``material.damping``,
    ``gravity.g``, ``loads[k].value...``) that become symbols ``m.p`` (identification, robust
    design); the others keep the scene's values. Example::

        m = ocp_model(load_scene("arm.toml"), controls=["root_torque"])
        x_next = m.x + h * m.f(m.x, m.u)     # any transcription, with plain casadi symbols
    """
    model = build_model(scene, inputs=tuple(controls))
    if model.has_pivot:
        raise ValueError(f"controls {tuple(controls)!r}: pivot inputs are not supported in an OCP")
    keys = [t.key for t in model.parameters]
    unknown = [k for k in parameters if k not in keys]
    if unknown:
        raise ValueError(f"parameters {unknown!r}: not runtime parameters of this scene; "
                         f"they are {[k for k in keys if k]}")
    dae = eliminated(model.system)
    x, u = dae.x, ca.MX.sym("u", len(controls))
    p_sym = ca.MX.sym("p", len(parameters))
    # u of the model: the controls, then the table's numbers; the asked-for ones symbolic
    values = [ca.DM(d) for d in model.default_u()]
    for i, key in enumerate(parameters):
        values[keys.index(key)] = p_sym[i]
    given = ca.vertcat(u, *values[len(controls):])
    ode = ca.substitute([dae.ode], [dae.t, dae.p], [ca.MX(0.0), given])[0]
    e, v = dae.coordinates(x, 0.0, given)
    lam = ca.MX(model.system.m, 1)
    if model.system.m:
        lam = model.system.multipliers_function()(e, v, 0.0, given)
    y = model.output_function(e, v, 0.0, given, lam)
    outputs = {name: y[i] for i, name in enumerate(model.output_names[1:])}
    outputs["root_angle"] = model.beam.section_angle(e, "root")
    x_rest = np.array(dae.state(model.beam.e0, np.zeros(model.beam.n))).ravel()
    args, labels = ([x, u, p_sym], ["x", "u", "p"]) if parameters else ([x, u], ["x", "u"])
    coords = ca.Function("coordinates", args, [e, v], labels, ["e", "v"])
    nq = x.numel() // 2
    q, w = ca.MX.sym("q", nq), ca.MX.sym("w", nq)
    split = ca.substitute([ode], [x], [ca.vertcat(q, w)])[0]
    return OcpModel(x, u, tuple(controls), ode, ca.Function("f", args, [ode], labels, ["ode"]),
                    outputs, coords, dae.state, x_rest, model, q=q, w=w, qdot=split[:nq],
                    wdot=split[nq:], p=p_sym, parameters=tuple(parameters))


def _rotate_pairs(angle: float, values: np.ndarray) -> np.ndarray:
    """Every consecutive pair of ``values`` (x, y components) turned counter-clockwise by angle."""
    c, s = np.cos(angle), np.sin(angle)
    pairs = np.reshape(np.asarray(values, float), (-1, 2))
    return (pairs @ np.array([[c, s], [-s, c]])).ravel()


def _about_root(beam) -> tuple[np.ndarray, np.ndarray]:
    """The reference coordinates with positions taken relative to the root node, and the shift
    (root position in every position slot, zero in the gradient slots) that undoes it."""
    e0 = np.asarray(beam.e0, float)
    root = e0[beam.mesh.node_dofs("root")[:2]]
    positions = np.zeros(beam.n, bool)
    for node in range(beam.mesh.n_nodes):
        positions[beam.mesh.node_dofs(node)[:2]] = True
    shift = np.where(positions, np.tile(root, beam.n // 2), 0.0)
    return e0 - shift, shift


def rigid_rotation(ocp: OcpModel, angle: float, rate: float = 0.0) -> np.ndarray:
    """The state x of the reference configuration turned by ``angle`` (rad, ccw) about the root
    node and turning at ``rate`` (rad/s): positions r -> r_0 + R (r - r_0), gradients r_x, r_y
    -> R r_x, R r_y, and their velocities rate R(angle + pi/2) (r - r_0), rate R(angle + pi/2) r_x.

    ANCF energies are invariant under rigid motion, so at rate 0 this is a stress-free rest
    state; with a pin at the root it is the only one at that angle.
    """
    beam = ocp.model.beam
    relative, shift = _about_root(beam)
    e = _rotate_pairs(angle, relative) + shift
    v = rate * _rotate_pairs(angle + np.pi / 2, relative)
    return np.array(ocp.state(e, v)).ravel()


def pin_inertia(ocp: OcpModel) -> float:
    """Moment of inertia (kg m^2) of the rigid reference beam about its root node.

    v' M v with v = d/d(angle) of the rigidly turned coordinates, from the model's own mass
    matrix: m L^2 / 3 for the cable element, m (L^2 / 3 + h^2 / 12) for the shear element.
    """
    beam = ocp.model.beam
    relative, _ = _about_root(beam)
    v = _rotate_pairs(np.pi / 2, relative)  # d/da R(a) u at a = 0 is R(pi/2) u
    return float(v @ (np.array(ca.densify(beam.M)) @ v))


def elastic_modes(ocp: OcpModel, x_rest) -> tuple[np.ndarray, np.ndarray]:
    """Undamped linear modes about the rest state ``x_rest`` (zero controls).

    Returns
    -------
    omega : numpy.ndarray
        Angular frequencies (rad/s), ascending; the rigid rotation about a pin comes first (0).
    shapes : numpy.ndarray
        (n_q, n_q) mode shapes in the coordinates q, one column per frequency. Modal
        coordinates of a deviation dq are ``numpy.linalg.solve(shapes, dq)``.
    """
    nq = ocp.x.numel() // 2
    A = np.array(ca.Function("A", [ocp.x, ocp.u], [ca.jacobian(ocp.ode, ocp.x)])(
        x_rest, np.zeros(ocp.u.numel())))
    stiffness = -A[nq:, :nq]  # Mr^-1 K: symmetric-definite in the mass inner product
    w2, shapes = sla.eig(stiffness)
    order = np.argsort(w2.real)
    return np.sqrt(np.maximum(w2.real[order], 0.0)), shapes[:, order].real


@dataclass(frozen=True)
class PolarCoordinates:
    """The coordinates q of a beam pinned or clamped at the root, in magnitude-angle form.

    Each free position r_i becomes the chord r_i - r_(i-1) to the previous node as (length / l,
    angle), each free gradient vector (r_x, r_y) as (length, angle); a vector with one component
    fixed by a clamp stays Cartesian. Stretches then are single variables and a rotation, of one
    vector or of the whole beam, changes angles only: a Newton step that turns the beam does not
    stretch it (in Cartesian coordinates the linearised rotation stretches by angle^2 / 2, which
    the axial stiffness turns into huge force residuals).

    Attributes
    ----------
    items : tuple
        Per variable pair: (kind, q index of the x component, base), kind ``"chord"`` (base: the
        previous node's position, a q index pair or a constant), ``"vector"`` or ``"cartesian"``.
    l : float
        Element length (m), the scale of chord lengths.
    """

    items: tuple
    l: float
    n_q: int

    @classmethod
    def of(cls, ocp: OcpModel) -> "PolarCoordinates":
        """The polar form of ``ocp``'s coordinates; the root position must be fixed by a joint."""
        beam = ocp.model.beam
        nq = ocp.x.numel() // 2
        where = -np.ones(beam.n, int)  # q index of every nodal coordinate, -1 if eliminated
        picked = np.array(ocp.state(np.arange(beam.n, dtype=float), np.zeros(beam.n))).ravel()
        where[picked[:nq].astype(int)] = np.arange(nq)
        e_fixed, _ = ocp.coordinates(np.zeros(ocp.x.numel()), np.zeros(ocp.u.numel()))
        e_fixed = np.array(e_fixed).ravel()
        items, previous = [], None
        for node in range(beam.mesh.n_nodes):
            dofs = beam.mesh.node_dofs(node)
            for k in range(0, len(dofs), 2):
                i, j = where[dofs[k]], where[dofs[k + 1]]
                if k == 0:
                    if node == 0 and (i >= 0 or j >= 0):
                        raise ValueError("polar coordinates need the root position fixed by a joint")
                    if node > 0:
                        items.append(("chord", int(i), previous))
                    previous = int(i) if node > 0 else tuple(e_fixed[dofs[:2]])
                elif i >= 0 and j >= 0:
                    items.append(("vector", int(i), None))
                else:
                    items.extend(("cartesian", int(m), None) for m in (i, j) if m >= 0)
        return cls(tuple(items), beam.mesh.element_length, nq)

    @property
    def size(self) -> int:
        """Number of variables (= n_q)."""
        return self.n_q

    def q(self, p):
        """Coordinates q (casadi expression) of the polar variables ``p`` (n_q x 1)."""
        q, k = [None] * self.n_q, 0
        for kind, i, base in self.items:
            if kind == "cartesian":
                q[i] = p[k]
                k += 1
                continue
            direction = ca.vertcat(ca.cos(p[k + 1]), ca.sin(p[k + 1]))
            r = p[k] * direction if kind == "vector" else self.l * p[k] * direction + self._base(q, base)
            q[i], q[i + 1] = r[0], r[1]
            k += 2
        return ca.vertcat(*q)

    def of_q(self, q) -> np.ndarray:
        """Polar variables of coordinates ``q`` (numpy); angles in (-pi, pi] (unwrap in time)."""
        q = np.asarray(q, float)
        p = []
        for kind, i, base in self.items:
            if kind == "cartesian":
                p.append(q[i])
                continue
            r = q[i : i + 2] - (np.asarray(self._base(q, base), float) if kind == "chord" else 0.0)
            p.extend([np.hypot(*r) / (self.l if kind == "chord" else 1.0), np.arctan2(r[1], r[0])])
        return np.array(p)

    @staticmethod
    def _base(q, base):
        if isinstance(base, tuple):
            return ca.DM(base) if not isinstance(q, np.ndarray) else np.array(base)
        if isinstance(q, np.ndarray):
            return q[base : base + 2]
        return ca.vertcat(q[base], q[base + 1])
