"""The model of a scene as plain CasADi objects for optimal-control scripts.

Nothing to unwrap: states, controls, the ODE right-hand side and named outputs are casadi MX
expressions and Functions of the same model ``ancf run`` integrates (the eliminated-constraint
form of :mod:`casadi_models.dae`, so an OCP carries no multipliers and its constraints hold at
position level by construction).

Helpers for rest-to-rest problems of a pinned beam: :func:`rigid_rotation` (the stress-free rest
state turned about the root), :func:`pin_inertia` (the rigid-body inertia about the root),
:func:`elastic_modes` (linear modes about a rest state, for terminal conditions on the modes a
control grid resolves) and :class:`ancf_core.control.polar.PolarCoordinates` (the free nodal
vectors as magnitude and angle, a parametrisation for Newton-type solvers, see
``docs/optimal_control.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

from casadi_models.dae import eliminated, partition
from ancf_core.model.build import build_model


@dataclass(frozen=True)
class OcpModel:
    """ODE x' = f(x, u) of a scene, with named outputs.

    Attributes
    ----------
    x : casadi.MX
        States [q; w]: independent nodal coordinates (m, -) and their rates, one symbol.
    u : casadi.MX
        Controls, in the order of ``controls`` (units of :data:`ancf_core.model.outputs.INPUTS`).
    controls : tuple of str
        Control names.
    ode : casadi.MX or None
        Right-hand side x' (expression of x, u and p); None in the implicit form.
    f : casadi.Function or None
        (x, u) -> x', or (x, u, p) -> x' when the model has symbolic parameters; None in the
        implicit form.
    q, w : casadi.MX
        The same states as two symbols of their own (for tools that register states one by one).
    qdot, wdot : casadi.MX or None
        x' split, as expressions of x, u and p (explicit form).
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
    form : str
        ``"explicit"`` or ``"implicit"`` (:data:`FORMS`).
    M : casadi.DM
        Constant reduced mass matrix N' M N (kg, kg m, kg m^2 blocks), sparse; the rows and
        columns of quasi-static coordinates are zero.
    force : casadi.Function
        (x, u[, p]) -> F (N, N m): the reduced generalised forces, M w' = F.
    residual : casadi.Function
        (x, xdot, u[, p]) -> [q' - w; M w' - F], zero on solutions (both forms).
    quasi_static : numpy.ndarray
        Mask of the coordinates q held in equilibrium (no inertia): the cross-section vectors
        with ``quasi_static_section``, else none.
    polar : PolarCoordinates or None
        With ``coordinates="polar"``: the positions' polar form, x = [p; w] (p' = G(p) w in
        ``qdot``), :mod:`ancf_core.control.polar_model`; None for Cartesian states.
    cartesian : OcpModel or None
        The Cartesian model under a polar one (the helpers below take it); None otherwise.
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
    form: str = "explicit"
    M: ca.DM = None
    force: ca.Function = None
    residual: ca.Function = None
    quasi_static: np.ndarray = None
    polar: object = None
    cartesian: "OcpModel" = None

    def state_scale(self, angle: float, duration: float) -> np.ndarray:
        """Typical magnitudes of x for a slew by ``angle`` (rad) in ``duration`` (s): 1 for the
        positions (m, or polar lengths over l and angles, rad), the peak rigid rate
        1.5 angle / T for the rates (m/s): what the library's own transcription divides by."""
        nq = self.x.numel() // 2
        return np.concatenate([np.ones(nq), 1.5 * abs(angle) / duration * np.ones(nq)])

    def terminal(self, angle: float, omega_max: float) -> tuple[ca.Function, np.ndarray]:
        """(Function x -> [eta; eta'], omega): the modal coordinates (-) and modal rates (1/s),
        about the rest state turned by ``angle`` (rad), of the modes below ``omega_max``
        (rad/s; the rigid rotation included): zero at rest at the target. The library holds
        those with omega h < 3 (h the interval, :data:`ancf_core.control.slew_torques.MODE_CUTOFF`)
        and leaves the faster free. Divided by the rate scale, the rates read like the
        positions (:meth:`state_scale`)."""
        cart = self.cartesian or self
        xf = rigid_rotation(cart, angle)
        omega, shapes = elastic_modes(cart, xf)
        held = omega < omega_max
        P = ca.DM(modal_projection(cart, shapes)[held, :])
        nq = self.x.numel() // 2
        q = self.polar.q(self.x[:nq]) if self.polar is not None else self.x[:nq]
        out = ca.vertcat(ca.mtimes(P, q - xf[:nq]), ca.mtimes(P, self.x[nq:]))
        return ca.Function("terminal", [self.x], [out], ["x"], ["modes"]), omega[held]

    def output_function(self, names) -> ca.Function:
        """Function (x, u) -> the named outputs, one output each."""
        args, labels = [self.x, self.u], ["x", "u"]
        if self.parameters:
            args, labels = args + [self.p], labels + ["p"]
        return ca.Function("outputs", args, [self.outputs[n] for n in names], labels, list(names))


COORDINATES = ("cartesian", "polar")  # the positions as nodal coordinates, or polar vectors
FORMS = ("explicit", "implicit")
"""How :func:`ocp_model` writes the dynamics: the explicit ODE x' = f(x, u) (Mr^-1 inside, its
Jacobian dense), or M w' = F(q, w, u) with the constant reduced mass matrix M (sparse Jacobians,
for collocation on larger meshes)."""


def ocp_model(scene, controls=("root_torque",), parameters=(), form: str = "explicit",
              quasi_static_section: bool = False, coordinates: str = "cartesian") -> OcpModel:
    """The model of ``scene`` with ``controls`` as inputs, for an optimal-control problem.

    The joints must be linear with a constant Jacobian (pins, clamps); they are eliminated, so
    the states are the free nodal coordinates. ``parameters`` names scene keys of the parameter
    table (:mod:`ancf_core.model.parameters`: ``material.E``, ``material.damping``, ``gravity.g``,
    ``loads[k].value...``) that become symbols ``m.p`` (identification, robust design); the
    others keep the scene's values.

    ``form`` (:data:`FORMS`): ``"explicit"`` builds ``m.ode`` and ``m.f``; ``"implicit"`` only
    the residual ``m.residual`` (x, x', u[, p]) -> [q' - w; M w' - F], whose Jacobians keep the
    mesh's band structure. Both have ``m.M`` and ``m.force``.

    ``quasi_static_section`` (implicit form, shear-deformable elements): the cross-section
    vectors r_y carry no inertia (their rows of M are zero, so M w' = F holds them in
    equilibrium at every instant: F_y(q, w, u) = 0). This drops the rotary inertia rho I of the
    cross-sections, relative size (h / L)^2, and with it the section's thickness and shear modes
    (to 3.5e6 rad/s), which no control grid resolves.

    ``coordinates`` (:data:`COORDINATES`): ``"polar"`` writes the positions as the free nodal
    vectors' lengths and angles (:mod:`ancf_core.control.polar_model`, x = [p; w], p' = G(p) w):
    the coordinates in which Newton-type solvers converge on a slew. Example::

        m = ocp_model(load_scene("arm.toml"), controls=["root_torque"])
        x_next = m.x + h * m.f(m.x, m.u)     # any transcription, with plain casadi symbols
    """
    if form not in FORMS:
        raise ValueError(f"form={form!r}: one of {FORMS}")
    if coordinates not in COORDINATES:
        raise ValueError(f"coordinates={coordinates!r}: one of {COORDINATES}")
    if coordinates == "polar":
        # imported here: polar_model builds on this module (PolarCoordinates reads an OcpModel)
        from ancf_core.control.polar_model import polar_form

        return polar_form(ocp_model(scene, controls, parameters, form, quasi_static_section))
    model = build_model(scene, inputs=tuple(controls))
    if model.has_pivot:
        raise ValueError(f"controls {tuple(controls)!r}: pivot inputs are not supported in an OCP")
    if quasi_static_section and form != "implicit":
        raise ValueError("quasi_static_section=True needs form='implicit' (M is then singular)")
    if quasi_static_section and not model.beam.mesh.element.deformable_section:
        raise ValueError(f"quasi_static_section=True: beam.element={scene.beam.element!r} has no "
                         "cross-section coordinates")
    keys = [t.key for t in model.parameters]
    unknown = [k for k in parameters if k not in keys]
    if unknown:
        raise ValueError(f"parameters {unknown!r}: not runtime parameters of this scene; "
                         f"they are {[k for k in keys if k]}")
    s = model.system
    part = partition(s)
    nq = len(part.ind)
    x, u = ca.MX.sym("x", 2 * nq), ca.MX.sym("u", len(controls))  # one symbol (rockit et al.)
    q, w = x[:nq], x[nq:]
    p_sym = ca.MX.sym("p", len(parameters))
    # u of the model: the controls, then the table's numbers; the asked-for ones symbolic
    values = [ca.DM(d) for d in model.default_u()]
    for i, key in enumerate(parameters):
        values[keys.index(key)] = p_sym[i]
    given = ca.vertcat(u, *values[len(controls):])
    zero = ca.MX(0.0)
    e = ca.substitute(part.e_p, s.t, zero) + ca.mtimes(part.N, q)
    v = ca.mtimes(part.N, w)  # no pivot: the particular solution is constant
    force = ca.mtimes(part.N.T, ca.substitute([s.Q], [s.e, s.v, s.t, s.u], [e, v, zero, given])[0])
    M = part.reduced_mass(s.M)
    held = np.zeros(nq, bool)
    if quasi_static_section:
        held = _section_rows(model, part)
        M[held, :] = 0.0
        M[:, held] = 0.0
    M = ca.DM(ca.sparsify(ca.DM(M)))
    lam = ca.MX(s.m, 1)
    if s.m:
        lam = s.multipliers_function()(e, v, 0.0, given)
    y = model.output_function(e, v, 0.0, given, lam)
    outputs = {name: y[i] for i, name in enumerate(model.output_names[1:])}
    outputs["root_angle"] = model.beam.section_angle(e, "root")
    e0 = np.asarray(model.beam.e0, float)
    x_rest = np.concatenate([e0[part.ind], np.zeros(nq)])
    args, labels = ([x, u, p_sym], ["x", "u", "p"]) if parameters else ([x, u], ["x", "u"])
    ev, vv = ca.MX.sym("e", s.n), ca.MX.sym("v", s.n)
    ind = part.ind.tolist()
    state = ca.Function("state", [ev, vv], [ca.vertcat(ev[ind], vv[ind])], ["e", "v"], ["x"])
    xdot = ca.MX.sym("xdot", 2 * nq)
    q_own, w_own = ca.MX.sym("q", nq), ca.MX.sym("w", nq)  # the states as symbols of their own
    residual = ca.vertcat(xdot[:nq] - w, ca.mtimes(M, xdot[nq:]) - force)
    common = dict(
        x=x, u=u, controls=tuple(controls), outputs=outputs,
        coordinates=ca.Function("coordinates", args, [e, v], labels, ["e", "v"]),
        state=state, x_rest=x_rest, model=model, q=q_own, w=w_own, p=p_sym,
        parameters=tuple(parameters), form=form, M=M,
        force=ca.Function("force", args, [force], labels, ["F"]),
        residual=ca.Function("residual", [x, xdot] + args[1:], [residual],
                             ["x", "xdot"] + labels[1:], ["residual"]),
        quasi_static=held)
    if form == "implicit":
        return OcpModel(ode=None, f=None, **common)
    dae = eliminated(s)
    ode = ca.substitute([dae.ode], [dae.x, dae.t, dae.p], [x, zero, given])[0]
    split = ca.substitute([ode], [x], [ca.vertcat(q_own, w_own)])[0]
    return OcpModel(ode=ode, f=ca.Function("f", args, [ode], labels, ["ode"]),
                    qdot=split[:nq], wdot=split[nq:], **common)


def _section_rows(model, part) -> np.ndarray:
    """Mask of the independent coordinates that are cross-section vector components (r_y)."""
    names = model.beam.mesh.element.coord_names
    mesh = model.beam.mesh
    section = np.zeros(model.system.n, bool)
    for node in range(mesh.n_nodes):
        dofs = mesh.node_dofs(node)
        section[[d for d, name in zip(dofs, names) if name.endswith("_y")]] = True
    return section[part.ind]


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
    if ocp.polar is not None:  # the angles turned by the angle, not wrapped into (-pi, pi]
        from ancf_core.control.polar_model import polar_state

        x = np.array(ocp.cartesian.state(e, v)).ravel()
        near = ocp.x_rest[: len(x) // 2] + angle * ocp.polar.angles
        return polar_state(ocp.polar, x, near)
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
    """Undamped linear modes about the rest state ``x_rest`` (zero controls, scene parameters).

    K phi = omega^2 M phi with K = -dF/dq; quasi-static coordinates (no inertia) are condensed
    out, K_aa - K_ab K_bb^-1 K_ba, and follow each mode as phi_b = -K_bb^-1 K_ba phi_a.

    Returns
    -------
    omega : numpy.ndarray
        Angular frequencies (rad/s), ascending; the rigid rotation about a pin comes first (0).
    shapes : numpy.ndarray
        (n_q, n_modes) mode shapes in the coordinates q, one column per frequency; modal
        coordinates of a deviation dq are ``modal_projection(ocp, shapes) @ dq``.
    """
    K = stiffness(ocp, x_rest)
    M = np.array(ocp.M)
    b = np.asarray(ocp.quasi_static, bool)
    a = ~b
    Kc = K[np.ix_(a, a)]
    if b.any():
        coupling = np.linalg.solve(K[np.ix_(b, b)], K[np.ix_(b, a)])
        Kc = Kc - K[np.ix_(a, b)] @ coupling
    w2, phi = sla.eig(Kc, M[np.ix_(a, a)])
    order = np.argsort(w2.real)
    shapes = np.zeros((len(a), int(a.sum())))
    shapes[a] = phi[:, order].real
    if b.any():
        shapes[b] = -coupling @ shapes[a]
    return np.sqrt(np.maximum(w2.real[order], 0.0)), shapes


def modal_projection(ocp: OcpModel, shapes) -> np.ndarray:
    """P with P dq the modal coordinates of a deviation dq (n_q) in the modes ``shapes``:
    phi_i' M dq / (phi_i' M phi_i), exact for M-orthogonal modes (those of
    :func:`elastic_modes`); quasi-static coordinates, without inertia, take no part."""
    MS = np.array(ocp.M) @ shapes
    return MS.T / np.einsum("ij,ij->j", shapes, MS)[:, None]


def linearization(ocp: OcpModel, x, u=None) -> tuple[np.ndarray, ...]:
    """The generalized force and its derivatives at the state x and controls u (default zero),
    the scene's parameter values: F (N, N m), K = -dF/dq, D = -dF/dw and B = dF/du (dense).
    About an equilibrium they are the linear model M dw' = B du - K dq - D dw."""
    nq = ocp.x.numel() // 2
    args = [ocp.x, ocp.u] + ([ocp.p] if ocp.parameters else [])
    F = ocp.force(*args)
    J = ca.jacobian(F, ocp.x)
    fn = ca.Function("linearization", args, [F, -J[:, :nq], -J[:, nq:], ca.jacobian(F, ocp.u)])
    values = [x, np.zeros(ocp.u.numel()) if u is None else u] + scene_parameters(ocp)
    return tuple(np.array(v) for v in fn(*values))


def scene_parameters(ocp: OcpModel) -> list:
    """The argument p at the scene's values, as a list of one argument (empty without
    symbolic parameters): ``fn(x, u, *scene_parameters(ocp))`` calls the functions of
    both signatures, (x, u) and (x, u, p)."""
    if not ocp.parameters:
        return []
    table = {t.key: t.default for t in ocp.model.parameters}
    return [[table[k] for k in ocp.parameters]]


def stiffness(ocp: OcpModel, x) -> np.ndarray:
    """The tangent stiffness -dF/dq (N/m, N, N m) at the state x (n_q x n_q, dense), zero
    controls and the scene's parameter values."""
    return linearization(ocp, x)[1]
