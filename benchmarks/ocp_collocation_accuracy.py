"""How many Radau collocation intervals does the flexible arm need? (docs/optimal_control.md)

The rigid-optimal torque tau(t) = I theta_f 6 / T^2 (1 - 2 t / T) drives the arm of
``examples/scenes/flexible_arm_cable.toml`` (2 elements) for T = 0.22 s. The state at T is
computed two ways: by the collocation equations an OCP transcription imposes (Radau IIA of
degree d on M equal intervals, solved interval by interval with Newton) and by the project's own
integrator (CVODES through :class:`ancf_core.engine.stepper.Stepper`, rtol 1e-8, 100 steps per 5.5 ms).
The error is the largest difference of the modal coordinates (positions, and rates / omega) of
the first two elastic modes, which are what the OCP must bring to rest; it is printed for several
Kelvin-Voigt damping coefficients beta and written to ``benchmarks/data/ocp_collocation.csv``.

    python -m benchmarks.ocp_collocation_accuracy [--quick] [--out FILE]

About 3 minutes on two cores. ``--quick``: one beta, two grids; writes only with ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import casadi as ca
import numpy as np

from ancf_core.control.collocation import radau_matrix
from ancf_core.control.rest_to_rest import rigid_optimum
from ancf_core.engine.options import SolverOptions
from ancf_core.control.ocp import elastic_modes, ocp_model, pin_inertia, rigid_rotation
from ancf_core.scene import load_scene
from ancf_core.engine.stepper import Stepper

from benchmarks import provenance

ROOT = Path(__file__).resolve().parents[1]
T = 0.22  # s, as in the example
BETAS = (1e-4, 3e-4, 1e-3)  # s
GRIDS = ((3, 40), (3, 80), (3, 160), (5, 40), (5, 80))  # (degree, intervals); Newton from the
# previous state diverged on 20 intervals of degree 5 (h = 11 ms)
REFERENCE_STEPS = 4000  # Stepper steps over T, the torque held at each step's midpoint value


def collocation_state(ocp, torque, degree: int, M: int) -> np.ndarray:
    """State at T of the Radau IIA(degree) collocation equations on M intervals, ``torque(t)``
    (N m) linear on each interval between its end values."""
    nx, h = ocp.x.numel(), T / M
    tau, C = radau_matrix(degree)
    Z, xk, ua, ub = ca.MX.sym("Z", nx * degree), ca.MX.sym("x", nx), ca.MX.sym("a"), ca.MX.sym("b")
    X = ca.horzcat(xk, ca.reshape(Z, nx, degree))
    res = ca.vertcat(*[ca.mtimes(X, ca.DM(C[:, r])) - h * ocp.f(X[:, r], ua + tau[r] * (ub - ua))
                       for r in range(1, degree + 1)])
    residual = ca.Function("res", [Z, xk, ua, ub], [res])
    # Full Newton steps: a line search rejects the step that first overshoots the stiff axial
    # springs, from which plain Newton converges in a few iterations.
    newton = ca.rootfinder("step", "newton", residual, {
        "abstol": 1e-10, "max_iter": 100, "line_search": False, "error_on_fail": False})
    x = ocp.x_rest.copy()
    for k in range(M):
        a, b = torque(k * h), torque((k + 1) * h)
        z = np.array(newton(np.tile(x, degree), x, a, b)).ravel()
        worst = np.abs(np.array(residual(z, x, a, b))).max()
        if not worst < 1e-6:  # m (and m/s times s): round-off of the stiff forces stalls near 1e-8
            raise RuntimeError(f"collocation interval {k} of {M}: Newton residual {worst:.1e}")
        x = z[-nx:]
    return x


def reference_state(ocp, torque) -> np.ndarray:
    """State at T from the project's integrator (CVODES), the torque held at step midpoints."""
    stepper = Stepper(ocp.model, SolverOptions.of(ocp.model.scene))
    dt = T / REFERENCE_STEPS
    for k in range(REFERENCE_STEPS):
        stepper.step(dt, [torque((k + 0.5) * dt)])
    return np.array(stepper.x)


def modal_error(ocp, x, x_ref) -> float:
    """max |modal coordinate difference| of elastic modes 1 and 2 (positions, rates / omega)."""
    omega, shapes = elastic_modes(ocp, rigid_rotation(ocp, np.pi / 2))
    nq, inverse = len(omega), np.linalg.inv(shapes)
    d = np.concatenate([(inverse @ (x - x_ref)[:nq])[1:3], (inverse @ (x - x_ref)[nq:])[1:3] / omega[1:3]])
    return float(np.abs(d).max())


def main(argv=None) -> list[dict]:
    """Print the modal errors per (beta, grid); write the CSV with its provenance."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one beta, two grids")
    p.add_argument("--out", default=None, help="default benchmarks/data/ocp_collocation.csv")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.ocp_collocation_accuracy", argv))
    betas, grids = (BETAS[:1], GRIDS[:1] + GRIDS[3:4]) if args.quick else (BETAS, GRIDS)
    rows = []
    for beta in betas:
        scene = load_scene(ROOT / "examples" / "scenes" / "flexible_arm_cable.toml",
                           overrides=[f"material.damping={beta}"])
        ocp = ocp_model(scene, controls=["root_torque"])
        I_pin = pin_inertia(ocp)
        torque = lambda t: float(rigid_optimum(I_pin, np.pi / 2, T).torque(t))  # noqa: E731
        x_ref = reference_state(ocp, torque)
        for degree, M in grids:
            err = modal_error(ocp, collocation_state(ocp, torque, degree, M), x_ref)
            rows.append({"beta_s": beta, "degree": degree, "intervals": M, "h_ms": 1e3 * T / M,
                         "modal_error": err})
            print(f"beta {beta:.0e} s  Radau({degree}) x {M:3d}  h = {1e3 * T / M:5.2f} ms  "
                  f"modal error {err:.2e}", flush=True)
    out = provenance.output(args.out, provenance.DATA / "ocp_collocation.csv", args.quick)
    if out:
        provenance.write_csv(out, rows, prov, float_format=None)
    return rows


if __name__ == "__main__":
    main()
