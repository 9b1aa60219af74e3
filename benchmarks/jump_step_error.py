"""Bathe's error estimate on the step after an input change (issue 31, item 1): why adaptive
Bathe inside a 1 ms control loop takes 4x the steps of the held input.

::

    pin  o=====================================o  tip    examples/scenes/pendulum_root_torque.toml
      ^  root_torque = benchmarks.fmu_loop.pd_law, a new value every 1 ms, 6 cable elements

The loop runs on the Python one-step integrator (:class:`ancf_core.engine.onestep.PythonOneStep`,
the algorithm the C driver runs) to ``--at`` s; there, before and after the torque changes, one
step of each size ``h`` is attempted from the same state, and its error estimate (WRMS of the
positions, 1 = the tolerance) set beside the true local error: the same step's positions
against 64 substeps of the scheme (a converged local reference: its own error is 64^2 times
smaller). Also the Hosea-Shampine estimate on the whole differential state, velocities
included (``full``): y''' of every unknown from the second divided difference of y',
filtered by the Newton matrix as the positions' estimate is, at the cost of two residuals a
step. The engine's estimate weighs the error of the modes the Kelvin-Voigt damping makes
aperiodic (:mod:`ancf_core.engine.onestep_damping`): ``weighted`` is that estimate, and the true
error weighted the same way beside it; ``estimate`` and ``true`` are unweighted. The order is
log(error ratio) / log(h ratio) of the true errors between neighbouring h.

    python -m benchmarks.jump_step_error [--at 0.9] [--json FILE]

About 1 minute. Writes ``benchmarks/data/jump_step_error.json``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ancf_core.engine.onestep_method import error_constant
from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene

from benchmarks import provenance
from benchmarks.fmu_loop import H, SCENE, pd_law

DATA = provenance.DATA / "jump_step_error.json"
STEPS = (3.3e-4, 1.1e-4, 5e-5)  # s: the planned step before the change, and smaller ones
SUBSTEPS = 64


def full_state_estimate(solver, h: float, y, yp) -> float:
    """The WRMS estimate of the whole state's local error over the step just attempted by
    ``solver`` (from its t, y_n, y'_n through its first stage to ``y``, ``yp``)."""
    g = solver._c[0]
    t, yn, ypn, yg = solver.t, solver.y, solver.yp, solver._yg
    cj = (2.0 + math.sqrt(2.0)) / h
    ypg = -cj * yn - ypn + cj * yg
    ypg[solver._alg] = 0.0
    raw = 2.0 * error_constant(g) * h * ((yp - ypg) / (1.0 - g) - (ypg - ypn) / g)
    raw[solver._alg] = 0.0
    a = solver._res.args
    a[0][0], a[1][:], a[2][:] = t + h, y, yp + raw
    shifted = solver._res().copy()
    a[2][:] = yp
    # F is linear in y': the difference is dF/dy' times raw, exactly
    r = solver._cj_f * (shifted - solver._res())
    w = 1.0 / (solver._rtol * np.abs(yn) + solver._atol)
    p = solver._pos
    return float(np.sqrt(np.mean((solver._lu.solve(r)[p] * w[p]) ** 2)))


def attempts(solver) -> list[dict]:
    """Estimate, full-state estimate and true local error of one step of each of STEPS from the
    solver's present state (restored after each)."""
    t0, y0, yp0 = solver.t, solver.y.copy(), solver.yp.copy()
    w = 1.0 / (solver._rtol * np.abs(y0) + solver._atol)
    p = solver._pos
    rows, damped = [], solver._damped
    for h in STEPS:
        solver.init(t0, y0, yp0)
        flag, y, yp, weighted = solver._attempt(h)
        if flag:
            raise RuntimeError(f"the step of {h} s from t = {t0} s failed (flag {flag})")
        solver.init(t0, y0, yp0)
        solver._damped = None  # the same step, its estimate unweighted
        _, _, _, err = solver._attempt(h)
        solver._damped = damped
        full = full_state_estimate(solver, h, y, yp)
        solver.init(t0, y0, yp0)
        for _ in range(SUBSTEPS):
            flag, ys, yps, _ = solver._attempt(h / SUBSTEPS)
            solver.t, solver.y, solver.yp, solver._h_prev = solver.t + h / SUBSTEPS, ys, yps, 0.0
        error = (y - solver.y)[p]
        true = float(np.sqrt(np.mean((error * w[p]) ** 2)))
        if damped is not None:
            error = damped.weigh(error, solver._res.args[3])
        true_weighted = float(np.sqrt(np.mean((error * w[p]) ** 2)))
        rows.append({"h": h, "estimate": err, "weighted": weighted,
                     "full_state_estimate": full, "true": true, "true_weighted": true_weighted})
    solver.init(t0, y0, yp0)
    for a, b in zip(rows, rows[1:]):
        b["order"] = math.log(a["true"] / b["true"]) / math.log(a["h"] / b["h"])
    return rows


def measure(at: float) -> dict:
    """The loop to ``at`` (s), then the rows before and after the torque changes there."""
    scene = load_scene(SCENE, overrides=["solver.t_end=1.0", "solver.compiled=false"])
    model = build_model(scene)
    stepper = Stepper(model, SolverOptions.of(scene))
    stepper.set_inputs([0.0])
    for _ in range(round(at / H)):
        stepper.step(H, [pd_law(dict(zip(model.output_names, stepper.outputs())))])
    solver = stepper._ida
    before = attempts(solver)
    new = pd_law(dict(zip(model.output_names, stepper.outputs())))
    old = float(stepper._u[0])
    stepper.set_inputs([new])
    return {"t": at, "torque_change": new - old, "rtol": solver._rtol,
            "before": before, "after": attempts(solver)}


def markdown(result: dict) -> str:
    lines = ["| at t | h (s) | estimate | full-state estimate | true local error | order | "
             "estimate, weighted (the engine's) | true, weighted |",
             "|---|---|---|---|---|---|---|---|"]
    for key in ("before", "after"):
        for r in result[key]:
            order = f"{r['order']:.2f}" if "order" in r else "-"
            lines.append(f"| {key} the change | {r['h']:.2g} | {r['estimate']:.3g} | "
                         f"{r['full_state_estimate']:.3g} | {r['true']:.3g} | {order} | "
                         f"{r['weighted']:.3g} | {r['true_weighted']:.3g} |")
    return "\n".join(lines)


def main(argv=None) -> dict:
    """Measure, write and print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--at", type=float, default=0.9, help="s, the change looked at (default 0.9)")
    p.add_argument("--json", default=None, help="default benchmarks/data/jump_step_error.json")
    args = p.parse_args(argv)
    if not 0 < args.at < 1.0:
        p.error(f"--at {args.at}: within (0, 1) s")
    prov = provenance.envelope(provenance.command("benchmarks.jump_step_error", argv))
    result = measure(args.at)
    provenance.write_json(provenance.output(args.json, DATA), result, prov)
    print(f"torque change {result['torque_change']:.4g} N m at t = {args.at} s, "
          f"rtol {result['rtol']:.2g}")
    print(markdown(result))
    return result


if __name__ == "__main__":
    main()
