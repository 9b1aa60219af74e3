"""A user's multiple shooting on the polar OCP model (issue 32, item 2): does it converge, and
at what cost against the library's collocation?

::

          y
          ^    o  tip at rest at L (cos 60, sin 60) after T = 0.2 s
          |   /
     tau  |  /        the cable arm, 2 elements (examples/scenes/flexible_arm_cable.toml)
      ->  o===========o   min int tau^2, rest to rest

The script a CasADi user writes: ``casadi.Opti`` on the N + 1 grid states (scaled by
``m.state_scale``) and N piecewise-constant torques, the continuity rows through
``shooting_integrator(m, T / N).map(N)``, the terminal modes of ``m.terminal``, the sine torque
simulated by the same integrator as the guess, IPOPT with ``SHOOTING_IPOPT``
(:mod:`ancf_core.control.shooting`). The optimum is re-simulated by the project's integrator
(10 substeps an interval) for its residual vibration, against the rigid optimum's.

    python -m benchmarks.ocp_multiple_shooting [--intervals 10] [--strict] [--json FILE]
    python -m benchmarks.ocp_multiple_shooting --markdown   # the table of the stored data

About 5 minutes (31 IPOPT iterations of ~10 s: ten interval Jacobians of ~0.5 s each).
Writes ``benchmarks/data/ocp_multiple_shooting.json`` (``--strict``: IPOPT's tol 1e-6 without
its acceptable level, at most 40 iterations, ``ocp_multiple_shooting_strict.json``).
"""

from __future__ import annotations

import argparse
import json
import time

import casadi as ca
import numpy as np

from ancf_core.control.resimulation import residual_vibration, resimulate
from ancf_core.control.slew_torques import MODE_CUTOFF, rigid_optimum, sine_torque
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.ocp import SHOOTING_IPOPT, ocp_model, pin_inertia, shooting_integrator
from ancf_core.scene import load_scene

from benchmarks import provenance

SCENE = provenance.ROOT / "examples" / "scenes" / "flexible_arm_cable.toml"
DATA = provenance.DATA / "ocp_multiple_shooting.json"
DATA_STRICT = provenance.DATA / "ocp_multiple_shooting_strict.json"
ANGLE, T = np.radians(60.0), 0.2  # rad, s: the task
SUBSTEPS = 10  # the re-simulation's steps an interval


STRICT = {"acceptable_iter": 0, "max_iter": 40}  # --strict: IPOPT's tol only, 40 iterations


def solve(intervals: int, strict: bool = False) -> dict:
    """The shooting NLP on ``intervals`` intervals: IPOPT's status, iterations, CPU (s), the
    final constraint violation (IPOPT's inf_pr, of the scaled rows), int tau^2 over the rigid optimum's, the residual
    vibrations (m) of the optimum and of the rigid optimum re-simulated."""
    scene = load_scene(SCENE, overrides=["beam.elements=2"])
    m = ocp_model(scene, coordinates="polar")
    N, h = intervals, T / intervals
    inertia = pin_inertia(m.cartesian)
    u_scale, cost = 6 * inertia * ANGLE / T**2, 12 * inertia**2 * ANGLE**2 / T**3
    scale = np.asarray(m.state_scale(ANGLE, T), float)
    phi = shooting_integrator(m, h)
    tau = sine_torque((np.arange(N) + 0.5) * h, T, inertia, ANGLE)
    guess = [np.asarray(m.x_rest, float).ravel()]
    for k in range(N):
        guess.append(np.array(phi(x0=guess[-1], u=tau[k])["xf"]).ravel())
    opti = ca.Opti()
    xs, us = opti.variable(len(scale), N + 1), opti.variable(1, N)  # scaled unknowns
    x, u = ca.diag(ca.DM(scale)) @ xs, u_scale * us
    opti.subject_to(xs[:, 0] == ca.DM(guess[0] / scale))
    xf = phi.map(N)(x0=x[:, :N], u=u)["xf"]
    opti.subject_to((xf - x[:, 1:]) / ca.DM(scale) == 0)
    terminal, omega = m.terminal(ANGLE, MODE_CUTOFF / h)
    modal = np.concatenate([np.ones(len(omega)), scale[-1] * np.ones(len(omega))])
    opti.subject_to(terminal(x[:, N]) / ca.DM(modal) == 0)
    opti.minimize(h * ca.sumsqr(u) / cost)
    opti.set_initial(xs, np.array(guess).T / scale[:, None])
    opti.set_initial(us, tau / u_scale)
    opti.solver("ipopt", {"print_time": False}, {**SHOOTING_IPOPT, **(STRICT if strict else {}),
                                                 "print_level": 0, "sb": "yes"})
    cpu, wall = time.process_time(), time.time()
    try:
        sol = opti.solve()
    except RuntimeError:  # not converged: the last iterate, with IPOPT's status
        sol = opti.debug
    cpu, wall = time.process_time() - cpu, time.time() - wall
    stats = sol.stats()
    torque = np.array(sol.value(u)).ravel()
    stepper = Stepper(m.model, SolverOptions.of(scene))
    target = np.array([np.cos(ANGLE), np.sin(ANGLE)])
    optimal = residual_vibration(resimulate(stepper, np.repeat(torque, SUBSTEPS), h / SUBSTEPS),
                                 target)
    rigid = rigid_optimum(inertia, ANGLE, T).torque(
        (np.arange(N * SUBSTEPS) + 0.5) * h / SUBSTEPS)
    rigid_residual = residual_vibration(resimulate(stepper, rigid, h / SUBSTEPS), target)
    return {"intervals": N, "strict": strict, "status": stats["return_status"], "iterations": stats["iter_count"],
            "cpu_s": cpu, "wall_s": wall, "held_modes": len(omega),
            "constraint_violation": float(stats["iterations"]["inf_pr"][-1]),
            "objective": float(h * np.sum(torque**2) / cost), "residual_m": optimal,
            "rigid_residual_m": rigid_residual, "ratio": rigid_residual / optimal}


def markdown(rows) -> str:
    """The docs' table."""
    out = ["| intervals | IPOPT | iterations | CPU (s) | constraint violation | "
           "int tau^2 / rigid | residual (m) | rigid / optimal |",
           "|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['intervals']} | {r['status']} | {r['iterations']} | {r['cpu_s']:.0f} "
                   f"| {r['constraint_violation']:.1e} | {r['objective']:.3f} | "
                   f"{r['residual_m']:.1e} | {r['ratio']:.0f} |")
    return "\n".join(out)


def main(argv=None) -> list:
    """Solve for each ``--intervals``, write and print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--intervals", type=int, nargs="*", default=[10])
    p.add_argument("--json", default=None, help="default benchmarks/data/ocp_multiple_shooting.json")
    p.add_argument("--markdown", action="store_true", help="the table of the stored data")
    p.add_argument("--strict", action="store_true",
                   help="IPOPT's tol without the acceptable level, 40 iterations at most")
    args = p.parse_args(argv)
    if args.markdown:
        rows = json.loads((DATA_STRICT if args.strict else DATA).read_text())["rows"]
        print(markdown(rows))
        return rows
    bad = [n for n in args.intervals if n < 2]
    if bad:
        p.error(f"--intervals {bad[0]}: at least 2")
    prov = provenance.envelope(provenance.command("benchmarks.ocp_multiple_shooting", argv))
    path = provenance.output(args.json, DATA_STRICT if args.strict else DATA)
    rows = []
    for n in args.intervals:
        rows.append(solve(n, args.strict))
        r = rows[-1]
        print(f"{n} intervals: {r['status']}, {r['iterations']} iterations, CPU {r['cpu_s']:.0f} s,"
              f" {r['ratio']:.0f}x less vibration than the rigid optimum", flush=True)
        provenance.write_json(path, {"rows": rows, "task": {"elements": 2, "angle_deg": 60.0,
                                                            "duration_s": T}}, prov)
    print(markdown(rows))
    return rows


if __name__ == "__main__":
    main()
