"""Rest-to-rest slewing of a flexible arm by optimal control, on the project's own CasADi model.

::

          y
          ^    o  tip: at rest at (0, L) after time T, stress free
          |    |
          |    |            tau(t): torque on the root cross-section (counter-clockwise)
     tau  |    |
      ->  o=============================o  tip: at rest along +x at t = 0
    pin (0, 0)             L = 1 m         aluminium 5 mm (in plane) x 20 mm, g = 0

Problem: turn the arm of ``examples/scenes/flexible_arm_cable.toml`` (or ``flexible_arm.toml``,
shear element) by theta_f = 90 degrees in the fixed time T from rest to rest, minimising
int_0^T tau^2 dt. The model is :func:`ancf_core.ocp.ocp_model` of the scene: the ODE of the free
coordinates after eliminating the pin, x = [q; w].

Transcription (``docs/optimal_control.md`` says why): direct collocation, Radau IIA of degree 5 on
N intervals; the torque is continuous and piecewise linear between the N + 1 grid times and zero
at t = 0 and t = T. At the collocation points the free nodal vectors are NLP variables in
magnitude-angle form (:class:`ancf_core.ocp.PolarCoordinates`), the velocities w Cartesian.
Terminal conditions: the modal coordinates and rates, about the rigidly turned rest state, of the
rigid rotation and of the elastic modes the grid resolves (omega h < MODE_CUTOFF). IPOPT with the
exact Hessian.

Verification with the project's own integration (:class:`ancf_core.stepper.Stepper`, CVODES):
both torques, the optimal one and the rigid-body optimum tau(t) = I_pin theta_f 6 / T^2
(1 - 2 t / T), are held at their midpoint values over SUBSTEPS steps per interval; then both runs
continue with zero torque and the tip's deviation from the rigidly turned position (0, L) is
measured. ``ocp_flexible_arm.png`` (in ``out_dir``) shows both torques and both deviations.

Run ``python examples/ocp_flexible_arm.py [--element cable|shear] [--elements 2] [--N 40]
[--T 0.22] [--out DIR] [--no-show]``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import matplotlib
import numpy as np

_BACKEND = matplotlib.get_backend()  # the interactive one, before ancf_core.plots selects Agg

from ancf_core.solver_options import SolverOptions
from ancf_core.codecache import compiler  # noqa: E402
from ancf_core.ocp import (PolarCoordinates, elastic_modes, ocp_model, pin_inertia,  # noqa: E402
                           rigid_rotation)
from ancf_core.scene import load_scene  # noqa: E402
from ancf_core.stepper import Stepper  # noqa: E402

import matplotlib.pyplot as plt  # noqa: E402

SCENES = Path(__file__).resolve().parent / "scenes"
THETA_F = np.pi / 2  # rad, the slewing angle
BETA_L1 = 3.926602312  # first root of tan(x) = tanh(x): pinned-free beam, first elastic mode
DEGREE = 5  # Radau IIA stages: order 9 at the interval ends, L-stable
MODE_CUTOFF = 3.0  # omega h below which a mode is held at rest at T. Per interval, on a free
# oscillation, Radau IIA(5) keeps amplitude and phase to 1e-4 and 1e-5 at omega h = 3 (degree 3:
# 5 % and 1.2 %); far above it damps (x 0.57 per interval at omega h = 6 for degree 3), and such
# modes the grid, and a torque linear over an interval, cannot shape: they are left free
AFTER = 1.0  # s simulated with zero torque after T to measure the residual vibration
DT_AFTER = 2e-3  # s between samples of the residual vibration (mode 2 of 2 cable elements: 15 ms)
SUBSTEPS = 10  # re-simulation steps per OCP interval, the torque held at each step's midpoint value:
# a piecewise-linear torque so applied gives the same residual vibration to 1 % as 40 steps do
IPOPT = {
    "ipopt.tol": 1e-8,
    # The filter may accept up to theta_max_fact times the initial infeasibility (default 1e4).
    # Newton steps that turn nodal vectors stretch the stiff axial springs to second order; at 1e4
    # IPOPT accepted steps to infeasibility 1e3 and took 150-300 iterations to recover, at 1 it
    # took 40-120 (2 cable elements, N = 40).
    "ipopt.theta_max_fact": 1.0,
    # MUMPS pivot tolerance (default 1e-6): the collocation rows of the stiff axial modes make
    # the KKT matrix badly scaled; with the default MUMPS misjudged its inertia and IPOPT kept
    # regularising the Hessian (delta_w ~ 0.1) and crawled (300 iterations, unconverged).
    "ipopt.mumps_pivtol": 1e-4,
    "ipopt.max_iter": 500,
    # The NLP's functions as SX: 0.2 s per iteration instead of 0.45 s (2 cable elements, N = 40).
    "expand": True,
    "ipopt.print_level": 0,
    "print_time": False,
}


def arm_scene(element: str = "cable", elements: int = 2):
    """The flexible-arm scene with ``elements`` elements of type ``element``."""
    name = "flexible_arm_cable.toml" if element == "cable" else "flexible_arm.toml"
    return load_scene(SCENES / name, overrides=[f"beam.elements={elements}",
                                                 f"beam.element={element}"])


def first_bending_frequency(scene) -> float:
    """omega_1 (rad/s) of the pinned-free Euler-Bernoulli beam: (beta L)^2 sqrt(E I / (rho A L^4))."""
    b, m = scene.beam, scene.material
    I, A = b.width * b.height**3 / 12.0, b.width * b.height
    return BETA_L1**2 * np.sqrt(m.E * I / (m.rho * A * b.length**4))


def rigid_optimal_torque(t, T: float, I_pin: float):
    """tau(t) (N m) minimising int tau^2 for the rest-to-rest turn of a rigid body by THETA_F."""
    return I_pin * THETA_F * 6.0 / T**2 * (1.0 - 2.0 * np.asarray(t) / T)


def sine_torque(t, T: float, I_pin: float):
    """tau(t) (N m) of the rigid rest-to-rest turn theta(t) = theta_f (t/T - sin(2 pi t/T) / (2 pi)):
    zero at both ends, the initial guess."""
    return I_pin * THETA_F * 2.0 * np.pi / T**2 * np.sin(2.0 * np.pi * np.asarray(t) / T)


def radau_matrix(degree: int):
    """Radau IIA points tau (with 0 prepended) and C[j, r] = l_j'(tau_r) of their Lagrange basis."""
    tau = np.append(0.0, ca.collocation_points(degree, "radau"))
    C = np.zeros((degree + 1, degree + 1))
    for j in range(degree + 1):
        basis = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        C[j] = np.polyder(basis)(tau)
    return tau, C


@dataclass
class Transcription:
    """The NLP of one (ocp, N, T): solver, scales and the maps between NLP and model variables."""

    ocp: object
    polar: PolarCoordinates
    N: int  # torque intervals
    substeps: int  # collocation intervals per torque interval
    degree: int  # Radau IIA stages per collocation interval
    T: float
    h: float  # collocation interval (s)
    tau: np.ndarray
    x_scale: np.ndarray  # states x = [q; w]: 1 and 1.5 theta_f / T (the peak rigid rate)
    u_scale: float  # 6 I_pin theta_f / T^2, the peak rigid-optimal torque (N m)
    modes: np.ndarray  # omega (rad/s) of the modes held at rest at T
    solver: ca.Function
    defects: ca.Function  # (Z_k, x_k, u_k, u_k+1) -> collocation residuals of one interval


def transcribe(ocp, N: int, T: float, substeps: int = 1, hold_cutoff: float | None = None,
               ipopt: dict | None = None, degree: int = DEGREE) -> Transcription:
    """Direct Radau collocation of the rest-to-rest problem (see the module docstring).

    N torque intervals, each of ``substeps`` collocation intervals. NLP variables: per collocation
    point the polar form of q and w / rate; the N - 1 interior grid torques / u_scale. Objective:
    int tau^2 over its rigid-body optimum I^2 theta_f^2 12 / T^3. Held at rest at T: the modes
    with omega h_col < ``hold_cutoff`` (default MODE_CUTOFF).
    """
    nx = ocp.x.numel()
    nq, d, M = nx // 2, degree, N * substeps
    h, (tau, C) = T / M, radau_matrix(degree)
    I_pin = pin_inertia(ocp)
    u_scale, rate = 6.0 * I_pin * THETA_F / T**2, 1.5 * THETA_F / T
    x_scale = np.concatenate([np.ones(nq), rate * np.ones(nq)])
    x0, xf = ocp.x_rest, rigid_rotation(ocp, THETA_F)

    Z, xk = ca.MX.sym("Z", nx * d), ca.MX.sym("x_k", nx)
    ua, ub = ca.MX.sym("u_a"), ca.MX.sym("u_b")  # torques at the interval's ends (N m)
    X = ca.horzcat(xk, ca.reshape(Z, nx, d))
    res = [(ca.mtimes(X, ca.DM(C[:, r])) - h * ocp.f(X[:, r], ua + tau[r] * (ub - ua))) / x_scale
           for r in range(1, d + 1)]
    defects = ca.Function("defects", [Z, xk, ua, ub], [ca.vertcat(*res)])

    polar = PolarCoordinates.of(ocp)
    V = ca.MX.sym("V", nx, M * d)  # per point: polar variables of q, then w / rate
    U = ca.MX.sym("U", 1, N - 1)  # interior grid torques / u_scale; zero at t = 0 and T
    u = u_scale * ca.horzcat(0, U, 0)
    weights = np.arange(substeps + 1) / substeps  # torque at the collocation interval ends
    ends = ca.vec(ca.mtimes(ca.DM(1 - weights), u[:, :-1]) + ca.mtimes(ca.DM(weights), u[:, 1:]))
    ends = ca.reshape(ends, substeps + 1, N)
    ua_all = ca.vec(ends[:-1, :]).T
    ub_all = ca.vec(ends[1:, :]).T
    p = ca.MX.sym("p", nq)
    to_q = ca.Function("to_q", [p], [polar.q(p)]).map(M * d)
    Xc = ca.vertcat(to_q(V[:nq, :]), V[nq:, :] * rate)
    starts = ca.horzcat(ca.DM(x0), Xc[:, d - 1 : M * d - 1 : d])
    g = [ca.vec(defects.map(M)(ca.reshape(Xc, nx * d, M), starts, ua_all, ub_all))]

    omega, shapes = elastic_modes(ocp, xf)
    held = omega * h < (MODE_CUTOFF if hold_cutoff is None else hold_cutoff)
    P = ca.DM(np.linalg.inv(shapes)[held, :])  # modal coordinates of the held modes
    xT = Xc[:, -1]
    g += [ca.mtimes(P, xT[:nq] - xf[:nq]), ca.mtimes(P, xT[nq:]) / rate]
    a, b = u[:, :-1], u[:, 1:]
    J = T / N / 3.0 * ca.sum2(a**2 + a * b + b**2) / (I_pin**2 * THETA_F**2 * 12.0 / T**3)
    nlp = {"x": ca.vertcat(ca.vec(V), ca.vec(U)), "f": J, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("arm", "ipopt", nlp, {**IPOPT, **(ipopt or {})})
    return Transcription(ocp, polar, N, substeps, degree, T, h, tau, x_scale, u_scale, omega[held],
                         solver, defects)


def midpoint_torques(grid_torques, T: float, per_interval: int) -> np.ndarray:
    """The piecewise-linear torque through ``grid_torques`` (N + 1 values, N m) at the midpoints
    of ``per_interval`` equal steps per interval: what a Stepper holds over each step."""
    N = len(grid_torques) - 1
    t = (np.arange(N * per_interval) + 0.5) * T / (N * per_interval)
    return np.interp(t, np.linspace(0.0, T, N + 1), grid_torques)


def initial_guess(tr: Transcription, stepper: Stepper, grid_torques) -> np.ndarray:
    """NLP vector of ``grid_torques`` (N + 1 values, N m) and their motion.

    The motion at the collocation points comes from the project's integrator (CVODES, through
    ``stepper``, the torque held at each sub-step's midpoint value) and is then polished by Newton
    on each interval's collocation equations, so that the guess satisfies the discrete dynamics:
    IPOPT starts with the terminal conditions as its only infeasibility.
    """
    nx, d = tr.ocp.x.numel(), tr.degree
    nq = nx // 2
    newton = ca.rootfinder("polish", "newton", tr.defects, {
        "abstol": 1e-8, "abstolStep": 1e-11, "line_search": False, "max_iter": 30,
        "error_on_fail": False})  # full steps: the line search rejects the step that first
    # overshoots the stiff axial springs, from which plain Newton converges in 3-4 iterations
    fine = np.interp(np.linspace(0.0, tr.T, tr.N * tr.substeps + 1),
                     np.linspace(0.0, tr.T, tr.N + 1), grid_torques)
    stepper.reset()
    x, columns = np.array(stepper.x), []
    for k in range(tr.N * tr.substeps):
        ua, ub = fine[k], fine[k + 1]
        Z = []
        for r in range(1, d + 1):
            mid = 0.5 * (tr.tau[r] + tr.tau[r - 1])
            stepper.step((tr.tau[r] - tr.tau[r - 1]) * tr.h, [ua + mid * (ub - ua)])
            Z.append(stepper.x.copy())
        Z = np.concatenate(Z)
        polished = np.array(newton(Z, x, ua, ub)).ravel()
        if np.abs(np.array(tr.defects(polished, x, ua, ub))).max() < 1e-6:
            Z = polished
        columns.append(Z.reshape(d, nx).T)
        x = columns[-1][:, -1]
    X = np.hstack(columns)
    P = np.unwrap(np.column_stack([tr.polar.of_q(q) for q in X[:nq].T]), axis=1)
    V = np.vstack([P, X[nq:] / tr.x_scale[nq:, None]])
    return np.concatenate([V.ravel(order="F"), np.asarray(grid_torques)[1:-1] / tr.u_scale])


@dataclass(frozen=True)
class OcpSolution:
    """Optimal torques and solver statistics."""

    grid_torques: np.ndarray  # N m at the N + 1 grid times, linear in between
    objective: float  # int tau^2 / (its rigid-body optimum)
    status: str
    iterations: int
    solve_time: float  # s, wall clock of IPOPT including function evaluations


def solve(tr: Transcription, guess: np.ndarray) -> OcpSolution:
    """Run IPOPT from ``guess`` (equality constraints: lbg = ubg = 0)."""
    start = time.perf_counter()
    sol = tr.solver(x0=guess, lbg=0.0, ubg=0.0)
    wall = time.perf_counter() - start
    stats = tr.solver.stats()
    inner = tr.u_scale * np.array(sol["x"][-(tr.N - 1) :]).ravel()
    return OcpSolution(np.concatenate([[0.0], inner, [0.0]]), float(sol["f"]),
                       stats["return_status"], int(stats["iter_count"]), wall)


def resimulate(stepper: Stepper, torques, h: float, after: float = AFTER, dt: float = DT_AFTER) -> dict:
    """Hold each of ``torques`` (N m) for ``h`` (s), then zero torque for ``after`` (s), sampling
    every ``dt`` (s).

    Returns time (s), tip_x, tip_y (m), root_angle_T (rad, the root cross-section's angle at the
    end of the torque) and tip_angle_T (rad, atan2 of the tip position then).
    """
    names = stepper.model.output_names
    ix, iy = names.index("tip_x"), names.index("tip_y")
    stepper.reset()
    rows = [stepper.outputs()]
    for u in torques:
        stepper.step(h, [u])
        rows.append(stepper.outputs())
    e, _ = stepper.dae.coordinates(stepper.x, stepper.t, np.zeros(len(stepper.model.u_names)))
    root_angle = float(stepper.model.beam.section_angle(ca.DM(e), "root"))
    tip_angle = float(np.arctan2(rows[-1][iy], rows[-1][ix]))
    for _ in range(int(round(after / dt))):
        stepper.step(dt, [0.0])
        rows.append(stepper.outputs())
    y = np.array(rows)
    return {"time": y[:, 0], "tip_x": y[:, ix], "tip_y": y[:, iy], "root_angle_T": root_angle,
            "tip_angle_T": tip_angle, "torque": np.append(torques, 0.0)}


def tip_deviation(run: dict, L: float) -> np.ndarray:
    """|r_tip - L (cos theta_f, sin theta_f)| (m) at every sample of a run."""
    return np.hypot(run["tip_x"] - L * np.cos(THETA_F), run["tip_y"] - L * np.sin(THETA_F))


def plot(runs: dict, T: float, L: float, path: Path) -> Path:
    """Torques (top) and tip deviation from the turned rest position (bottom), both torques."""
    fig, (ax_u, ax_d) = plt.subplots(2, 1, figsize=(7.0, 6.0))
    for (label, run), colour in zip(runs.items(), ("C0", "C3")):
        t = run["time"]
        n = len(run["torque"]) - 1
        ax_u.step(np.arange(n + 1) * T / n, run["torque"], where="post", color=colour, label=label)
        after = t >= T - 1e-12
        ax_d.semilogy(t[after], np.maximum(tip_deviation(run, L)[after], 1e-7), color=colour,
                      lw=0.8, label=label)
    ax_u.set(xlabel="time (s)", ylabel="root torque (N m)", xlim=(0.0, 1.05 * T),
             title=f"90 degree rest-to-rest turn in T = {T:g} s")
    ax_d.set(xlabel="time (s)", ylabel="|tip - (0, L)| after T (m)")
    for ax in (ax_u, ax_d):
        ax.axvline(T, color="k", lw=0.6, ls=":")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(show_plot: bool = False, out_dir=None, elements: int = 2, element: str = "cable",
         N: int = 40, T: float = 0.22, substeps: int = 1, hold_cutoff: float | None = None,
         ipopt: dict | None = None, degree: int = DEGREE) -> dict:
    """Solve the OCP, re-simulate its torque and the rigid-optimal one, plot, return the numbers.

    Returns
    -------
    dict
        ``omega_1`` (rad/s: ``analytic`` beam theory, ``model`` the linearised model), ``period_1``
        (s), ``T`` (s), ``I_pin`` (kg m^2), ``held_modes`` (rad/s), ``status``, ``iterations``,
        ``solve_time`` (s), ``objective`` (int tau^2 over the rigid optimum), ``grid_torques``
        (N m at the N + 1 grid times);
        for ``ocp`` and ``rigid``: ``angle_error`` (rad, tip angle at T minus 90 degrees),
        ``root_angle_error`` (rad), ``residual`` (m, max tip deviation from (0, L) after T);
        ``residual_ratio`` (rigid / ocp) and ``figure`` (the PNG path).
    """
    if show_plot:
        plt.switch_backend(_BACKEND)
    out = Path("out/ocp_flexible_arm" if out_dir is None else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scene = arm_scene(element, elements)
    ocp = ocp_model(scene, controls=["root_torque"])
    stepper = Stepper(ocp.model, SolverOptions.of(ocp.model.scene.solver,
                                                  compiled=compiler() is not None))
    tr = transcribe(ocp, N, T, substeps, hold_cutoff, ipopt, degree)
    I_pin = pin_inertia(ocp)
    t_grid = np.linspace(0.0, T, N + 1)
    sol = solve(tr, initial_guess(tr, stepper, sine_torque(t_grid, T, I_pin)))

    h, fine = T / N, (np.arange(N * SUBSTEPS) + 0.5) * T / (N * SUBSTEPS)
    runs = {"optimal (flexible model)": resimulate(
                stepper, midpoint_torques(sol.grid_torques, T, SUBSTEPS), h / SUBSTEPS),
            "rigid-body optimal": resimulate(stepper, rigid_optimal_torque(fine, T, I_pin),
                                             h / SUBSTEPS)}
    L = scene.beam.length
    numbers = {"omega_1": {"analytic": first_bending_frequency(scene),
                           "model": float(elastic_modes(ocp, ocp.x_rest)[0][1])},
               "T": T, "N": N, "I_pin": I_pin, "held_modes": tr.modes, "status": sol.status,
               "iterations": sol.iterations, "solve_time": sol.solve_time,
               "objective": sol.objective, "grid_torques": sol.grid_torques}
    numbers["period_1"] = 2 * np.pi / numbers["omega_1"]["analytic"]
    for key, run in zip(("ocp", "rigid"), runs.values()):
        after = run["time"] >= T - 1e-12
        numbers[key] = {"angle_error": run["tip_angle_T"] - THETA_F,
                        "root_angle_error": run["root_angle_T"] - THETA_F,
                        "residual": float(tip_deviation(run, L)[after].max())}
    numbers["residual_ratio"] = numbers["rigid"]["residual"] / numbers["ocp"]["residual"]
    numbers["figure"] = plot(runs, T, L, out / "ocp_flexible_arm.png")
    if show_plot:
        plt.show()
    return numbers


def summary(n: dict) -> str:
    """The key numbers as text."""
    lines = [f"first bending mode: {n['omega_1']['analytic']:.1f} rad/s (beam theory), "
             f"{n['omega_1']['model']:.1f} rad/s (model); period {n['period_1'] * 1e3:.1f} ms; "
             f"T = {n['T']:g} s = {n['T'] / n['period_1']:.2f} periods, N = {n['N']}",
             f"I_pin = {n['I_pin']:.6g} kg m^2; modes held at rest: "
             + ", ".join(f"{w:.1f}" for w in n["held_modes"]) + " rad/s",
             f"IPOPT: {n['status']}, {n['iterations']} iterations, {n['solve_time']:.1f} s; "
             f"int tau^2 = {n['objective']:.4f} x rigid optimum"]
    for key, label in (("ocp", "optimal torque"), ("rigid", "rigid-optimal torque")):
        r = n[key]
        lines.append(f"{label:22s} angle error at T {r['angle_error']:+.2e} rad (root section "
                     f"{r['root_angle_error']:+.2e}), max tip deviation after T {r['residual']:.3e} m")
    lines.append(f"residual vibration ratio rigid / optimal: {n['residual_ratio']:.1f}")
    return "\n".join(lines)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--element", default="cable", choices=("cable", "shear"))
    parser.add_argument("--elements", type=int, default=2)
    parser.add_argument("--N", type=int, default=40, help="collocation intervals")
    parser.add_argument("--T", type=float, default=0.22, help="manoeuvre time (s)")
    parser.add_argument("--out", default=None, help="folder for the PNG")
    parser.add_argument("--no-show", action="store_true", help="write the PNG only")
    args = parser.parse_args()
    print(summary(main(show_plot=not args.no_show, out_dir=args.out, elements=args.elements,
                       element=args.element, N=args.N, T=args.T)))
