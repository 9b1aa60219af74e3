"""Does an L-stable Radau IIA keep its step count as the mesh is refined? Hairer's RADAU5.

docs/performance.md ("Accuracy") finds BDF-5's step held by the mesh's fastest mode, which grows
as the element count n, so the default-accuracy run costs n^1.6. The remedy it names is an
L-stable integrator of high order that steps over the fast modes and follows the slow ones; this
study measures whether one does: Hairer's RADAU5 (Radau IIA, order 5, its C port in Assimulo's
``Radau5ODE``) on the default pendulum's eliminated ODE (the same equations as
:func:`tests.integration.scipy_baseline.simulate_scipy`, compiled right-hand side and exact Jacobian), 1 s,
on meshes of ``--elements`` at ``--rtols`` (atol = rtol / 100). Per run: accepted steps,
Jacobians, LU factorisations, error-test failures, and the node error against the converged IDA
run of the same mesh (:func:`benchmarks.accuracy_scan.reference_run`, the calibration's error).

The eliminated ODE's Jacobian is dense (the inverse of the reduced mass matrix), so the CPU here
grows as n^3 and is not what a sparse Radau IIA on the index-1 DAE would cost: read the step
counts, which such an integrator would share (the same method, step control and error estimate).

    python -m benchmarks.radau_mesh [--elements 6 12 24] [--rtols 1e-1 1e-2 1e-3]
        [--vel-ratios 1 100] [--json F]
    python -m benchmarks.radau_mesh --markdown     # the table of the stored data

~3 min; 48 elements add ~4 min per setting. Cells of the table: steps, Jacobians, node error.
Needs ``pip install -e ".[bench]"`` (Assimulo's wheels are published as ``assimulo-testing``).
Writes ``benchmarks/data/radau_mesh.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from tests.integration.scipy_baseline import compiled_ode_functions, output_times, rest_state
from ancf_core.model.build import build_model
from ancf_core.run.simulation import evaluate_outputs

from benchmarks import accuracy_scan, provenance
from benchmarks.accuracy_calibration import DATA, pendulum_mesh


def radau_run(model, rtol: float, reference, vel_ratio: float = 1.0) -> dict:
    """One RADAU5 run of ``model`` at ``rtol``: its counts, CPU (s) and node error (m) against
    ``reference`` (Results of the same scene). atol = rtol / 100 on the coordinates (m, -) and
    ``vel_ratio`` times that on their rates (m/s, 1/s), as ``solver.atol_v`` does for IDA."""
    from assimulo.problem import Explicit_Problem
    from assimulo.solvers import Radau5ODE

    dae, rhs, jac = compiled_ode_functions(model)
    u = model.default_u()
    x0 = rest_state(dae, model)
    times = output_times(model.scene.solver)
    problem = Explicit_Problem(lambda t, x: np.array(rhs(t, x, u)).ravel(), x0, 0.0)
    problem.jac = lambda t, x: np.array(jac(t, x, u))
    solver = Radau5ODE(problem)
    solver.verbosity = 50  # quiet
    solver.usejac = True
    half = x0.size // 2  # x = [q; w]
    solver.rtol = rtol
    solver.atol = np.r_[np.full(half, rtol * 1e-2), np.full(half, rtol * 1e-2 * vel_ratio)]
    cpu = time.process_time()
    t, X = solver.simulate(float(times[-1]), ncp_list=times)
    cpu = time.process_time() - cpu
    t, X = np.asarray(t), np.asarray(X).T
    at = np.searchsorted(t, times - 1e-12)  # the requested output times among those returned
    if not np.allclose(t[at], times, rtol=0, atol=1e-9):
        raise RuntimeError("RADAU5 did not return the requested output times")
    e, v = dae.split(X[:, at], times, u)
    results = evaluate_outputs(model, times, e, v, {}, compiled=True)
    stats = solver.statistics
    return {"rtol": rtol, "vel_ratio": vel_ratio, "steps": int(stats["nsteps"]),
            "jacobians": int(stats["njacs"]), "lu": int(stats["nlus"]),
            "error_test_failures": int(stats["nerrfails"]), "rhs": int(stats["nfcns"]), "cpu_s": cpu,
            "error_m": accuracy_scan.position_error(results, reference, model.scene)}


def study(elements, rtols, vel_ratios=(1.0,), log=print) -> dict:
    """Per mesh: the reference check (m) and one RADAU5 run per rtol and velocity ratio; per
    setting, the exponent of steps against elements (log-log fit)."""
    rows = []
    for n in elements:
        scene = pendulum_mesh(n, "solver.t_end=1.0")
        reference, check = accuracy_scan.reference_run(accuracy_scan.Runner(scene), "index1")
        model = build_model(scene)
        runs = []
        for vel_ratio in vel_ratios:
            for rtol in rtols:
                r = radau_run(model, rtol, reference, vel_ratio)
                runs.append(r)
                log(f"{n:3d} elements, rtol {rtol:g}, atol_v {vel_ratio:g} atol: {r['steps']} "
                    f"steps, {r['jacobians']} Jacobians, {r['error_m']:.2e} m, {r['cpu_s']:.1f} s")
        rows.append({"elements": n, "reference_check_m": check, "runs": runs})
    growth = []
    if len(rows) > 1:
        for k in range(len(rows[0]["runs"])):
            steps = [row["runs"][k]["steps"] for row in rows]
            growth.append(float(np.polyfit(np.log(elements), np.log(steps), 1)[0]))
    return {"rows": rows, "steps_exponent": growth}


def markdown(result: dict, scaling: dict | None = None) -> str:
    """The study as a Markdown table; ``scaling``: accuracy_scaling.json's rows, whose BDF-5
    steps at the default accuracy are set beside."""
    settings = [(r["rtol"], r["vel_ratio"]) for r in result["rows"][0]["runs"]]
    bdf = {r["elements"]: r["steps"] for r in (scaling or {}).get("rows", [])}
    lines = ["| elements | " + " | ".join(f"rtol {r:g}, atol_v {v:g} atol" for r, v in settings)
             + " | BDF-5 at the default accuracy: steps |",
             "|---:|" + "---|" * len(settings) + "---:|"]
    for row in result["rows"]:
        cells = [f"{r['steps']}, {r['jacobians']}, {r['error_m']:.1e}" for r in row["runs"]]
        lines.append(f"| {row['elements']} | " + " | ".join(cells)
                     + f" | {bdf.get(row['elements'], '-')} |")
    exps = result["steps_exponent"]
    if exps:
        lines.append("| steps ~ n^ | " + " | ".join(f"{x:.2f}" for x in exps)
                     + f" | {_exponent(bdf, [row['elements'] for row in result['rows']])} |")
    return "\n".join(lines)


def _exponent(steps: dict, elements) -> str:
    """Log-log slope of ``steps`` (elements -> steps) over ``elements``, '-' when not known."""
    n = [e for e in elements if e in steps]
    if len(n) < 2:
        return "-"
    return f"{np.polyfit(np.log(n), np.log([steps[e] for e in n]), 1)[0]:.2f}"


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--elements", nargs="*", type=int, default=[6, 12, 24])
    p.add_argument("--rtols", nargs="*", type=float, default=[1e-1, 1e-2, 1e-3])
    p.add_argument("--vel-ratios", nargs="*", type=float, default=[1.0, 100.0],
                   help="atol of the rates as multiples of atol")
    p.add_argument("--markdown", action="store_true", help="the table of the stored data")
    p.add_argument("--json", default=str(DATA / "radau_mesh.json"))
    args = p.parse_args(argv)
    scaling_file = DATA / "accuracy_scaling.json"
    scaling = json.loads(scaling_file.read_text()) if scaling_file.exists() else None
    if args.markdown:
        result = json.loads(open(args.json).read())
        print(markdown(result, scaling))
        return result
    for name, values in (("--rtols", args.rtols), ("--vel-ratios", args.vel_ratios)):
        if any(not math.isfinite(v) or v <= 0 for v in values):
            p.error(f"{name} must be positive, got {values}")
    prov = provenance.envelope(provenance.command("benchmarks.radau_mesh", argv),
                               extra=("assimulo-testing",))
    result = study(args.elements, args.rtols, args.vel_ratios)
    print(markdown(result, scaling))
    provenance.write_json(args.json, result, prov)
    return result


if __name__ == "__main__":
    main()
