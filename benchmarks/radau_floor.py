"""What a compiled Radau IIA would cost on this model: a floor from measured counts and unit costs.

Target B of issue 6 compares the fastest IDAS path with scipy's Radau. IDAS's BDF needs ~2000
steps whatever the tolerance (docs/performance.md), while Radau IIA (order 5, L-stable) takes
~100 steps at 1e-4 m; so would a Radau IIA written in C on the compiled model beat BDF there?
This script bounds it from below, without writing one:

- **counts** from scipy's Radau on the default pendulum (compiled right-hand side and Jacobian):
  accepted steps, right-hand sides, Jacobians and LU factorisations (scipy counts the real and
  the complex one of each step apart), and the tip error against the study's reference;
- **unit costs** on the compiled index-1 DAE that such an integrator would use (its Newton
  matrices are sparse, the eliminated ODE's are dense): one residual, one Jacobian, one CSparse
  LU factorisation and solve of the real matrix gamma/h [I 0; 0 0] - J (236 unknowns), and of
  the complex one as a real matrix of twice the size, real and imaginary parts interleaved
  (the ordering that keeps its fill at four times the real one's);
- the floor: residuals x t_res + Jacobians x t_jac + factorisations x t_fact + solves x t_solve,
  with one real and one complex solve per Newton iteration ((residuals - steps) / 3 of them,
  three stage residuals each) and one real solve per step for the error estimate. IDAS-like
  vector work, step-size control and the outputs are left out, so a real implementation costs
  more. A second floor counts one pair of factorisations per Jacobian, the least possible.

    python -m benchmarks.radau_floor [--rtols 1e-1 3e-2 1e-2] [--quick] [--json FILE]

About 10 s; writes ``benchmarks/data/radau_floor.json``. ``--quick``: rtol 1e-1 only; writes only
with ``--json``.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np
import scipy.integrate
import scipy.sparse as sp

from tests.integration.scipy_baseline import compiled_ode_functions, output_times, rest_state
from ancf_core.engine import codecache
from ancf_core.model.build import build_model
from ancf_core.scene import default_scene
from ancf_core.run.simulation import evaluate_outputs
from casadi_models.dae import build_dae

from benchmarks import provenance, references

# Radau IIA (3 stages): the real eigenvalue and the complex pair of the inverse of its matrix A,
# which scale the Newton matrices gamma/h - J and (alpha + i beta)/h - J (Hairer & Wanner IV.8)
GAMMA = 3.637834252744496
ALPHA, BETA = 2.681082873627752, 3.050430199247410


def scipy_counts(model, rtol: float, ref: np.ndarray) -> dict:
    """Accepted steps, evaluations, factorisations, CPU (s) and tip error (m) of scipy's Radau."""
    dae, rhs, jac = compiled_ode_functions(model)
    u = model.default_u()
    x0 = rest_state(dae, model)
    times = output_times(model.scene.solver)
    solver = scipy.integrate.Radau(lambda t, x: np.array(rhs(t, x, u)).ravel(), 0.0, x0,
                                   float(times[-1]), rtol=rtol, atol=rtol * 1e-2,
                                   jac=lambda t, x: jac(t, x, u).sparse())
    steps, pieces, cpu = 0, [], time.process_time()
    while solver.status == "running":
        solver.step()
        steps += 1
        pieces.append(solver.dense_output())
    cpu = time.process_time() - cpu
    ends = np.array([p.t for p in pieces])
    X = np.column_stack([x0] + [pieces[min(np.searchsorted(ends, t), len(pieces) - 1)](t)
                                for t in times[1:]])
    y = evaluate_outputs(model, times, *dae.split(X, times, u), compiled=True)
    tip = np.column_stack([y["tip_x"], y["tip_y"]])
    return {"rtol": rtol, "steps": steps, "nfev": solver.nfev, "njev": solver.njev,
            "nlu": solver.nlu, "scipy_cpu_s": cpu,
            "error_m": float(np.hypot(*(tip - ref).T).max())}


def _per_call(f, repeats: int) -> float:
    f()
    t = time.perf_counter()
    for _ in range(repeats):
        f()
    return (time.perf_counter() - t) / repeats


DAE_NAME = "ancf_dae"


def dae_function(name: str, d: dict) -> ca.Function:
    """A DAE dict as a Function of casadi.integrator's signature (t, x, z, p, u) -> (ode, alg,
    quad, zero), the form a compiled library exports."""
    empty = ca.MX(0, 1)
    args = [d["t"], d["x"], d.get("z", ca.MX.sym("z", 0, 1)), d["p"], ca.MX.sym("u", 0, 1)]
    return ca.Function(name, args, [d["ode"], d.get("alg", empty), empty, empty],
                       ca.dyn_in(), ca.dyn_out())


def dae_request(model, dae: Dae, role: str, make: Callable[[Dae], dict]) -> codecache.Request:
    """The library request of the DAE ``make(dae)`` of ``model`` for one use ``role``
    ("chunk", "step"), keyed by the model, the role, the form and the Baumgarte rate (1/s)."""
    baumgarte = model.scene.solver.baumgarte if dae.form == "index1" else 0.0  # others ignore it
    key = codecache.model_key(model, f"{role}-{dae.form}", float(baumgarte))
    return codecache.Request(key, (DAE_NAME,), lambda: [dae_function(DAE_NAME, make(dae))],
                             with_jacobian=(DAE_NAME,))


def dae_request(model, dae, role: str, make) -> codecache.Request:
    """The library of the semi-explicit DAE ``make(dae)`` with its Jacobian (this study only:
    the engine integrates the implicit form)."""
    baumgarte = model.scene.solver.baumgarte if dae.form == "index1" else 0.0
    key = codecache.model_key(model, f"{role}-{dae.form}", float(baumgarte))
    return codecache.Request(key, (DAE_NAME,), lambda: [dae_function(DAE_NAME, make(dae))],
                             with_jacobian=(DAE_NAME,))


def resolve_dae(model, dae, role: str, make, compiled) -> ca.Function:
    """The compiled semi-explicit DAE (``compiled`` must allow compiling)."""
    return codecache.load(dae_request(model, dae, role, make))[0][DAE_NAME]


def chunk_dae(dae) -> dict:
    """The semi-explicit DAE dict with p = [inputs; time offset (s)] (the layout this study's
    unit costs were first measured on: the model's u, then a time shift)."""
    t_off = ca.MX.sym("t_offset")
    ode, alg = ca.substitute([dae.ode, dae.alg], [dae.t], [dae.t + t_off])
    d = dae.casadi_dict()
    d["ode"] = ode
    if "alg" in d:
        d["alg"] = alg
    d["p"] = ca.vertcat(dae.p, t_off)
    return d


def unit_costs(model, h: float = 1e-2) -> dict:
    """Seconds per residual, Jacobian, LU factorisation and solve on the compiled index-1 DAE."""
    dae = build_dae(model.system, "index1", 0.0)
    F = resolve_dae(model, dae, "chunk", chunk_dae, True)  # (t, x, z, p, u) -> (ode, alg, ...)
    u = model.default_u()
    x0 = rest_state(dae, model)
    z0 = dae.initial_algebraic(model.system, model.beam.e0, np.zeros(model.system.n), 0.0, u)
    nx, nz, N = x0.size, z0.size, 2000
    p = np.concatenate([u, [0.0]])  # the chunk DAE's p: the model's u, then the time offset
    Fm = F.map(N)  # one Python call for N residuals: the C code's cost, not the wrapper's
    args = [ca.DM.zeros(1, N), ca.DM(np.tile(x0[:, None], (1, N))),
            ca.DM(np.tile(z0[:, None], (1, N))), ca.DM(np.tile(p[:, None], (1, N))),
            ca.DM(0, N)]
    t_res = _per_call(lambda: Fm(*args), 3) / N
    xs, zs = ca.MX.sym("x", nx), ca.MX.sym("z", nz)
    out = F(0.0, xs, zs, p, ca.MX(0, 1))
    J = ca.Function("J", [xs, zs], [ca.jacobian(ca.vertcat(out[0], out[1]), ca.vertcat(xs, zs))])
    Jm = J.map(50)
    jargs = [ca.DM(np.tile(x0[:, None], (1, 50))), ca.DM(np.tile(z0[:, None], (1, 50)))]
    t_jac = _per_call(lambda: Jm(*jargs), 3) / 50
    Jv = J(x0, z0).sparse()
    E = sp.diags(np.r_[np.ones(nx), np.zeros(nz)])
    real = (GAMMA / h * E - Jv).tocsc()
    B, C = ALPHA / h * E - Jv, BETA / h * E
    n = nx + nz
    order = np.ravel(np.column_stack([np.arange(n), n + np.arange(n)]))  # (re, im) per unknown
    cplx = sp.bmat([[B, -C], [C, B]]).tocsc()[order][:, order].tocsc()
    out = {"residual_s": t_res, "jacobian_s": t_jac, "unknowns": n}
    for name, A in (("real", real), ("complex", cplx)):
        A.sort_indices()
        S = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
        lin = ca.Linsol("lu", "csparse", S)
        vals = ca.DM(S, A.data.tolist())
        lin.sfact(vals)
        out[f"{name}_factorisation_s"] = _per_call(lambda: lin.nfact(vals), 200)
        b = ca.DM(np.random.default_rng(0).random((A.shape[0], 400)))
        out[f"{name}_solve_s"] = _per_call(lambda: lin.solve(vals, b), 3) / 400
        out[f"{name}_nnz"] = int(A.nnz)
    return out


def ours_at_1e4(model, repeats: int = 5) -> dict:
    """CPU (s, least of ``repeats``) and tip error setting of our fastest path near 1e-4 m, timed
    in the same run as the unit costs (the host's speed drifts; docs/performance.md)."""
    from dataclasses import replace

    from ancf_core.run.simulation import simulate

    scene = model.scene
    scene = replace(scene, solver=replace(scene.solver, rtol=1e-4, atol=1e-6, atol_v=1e-2,
                                          compiled=True))
    simulate(scene, model=model, progress=False)  # the libraries, compiled once and cached
    cpu = []
    for _ in range(repeats):
        t = time.process_time()
        r = simulate(scene, model=model, progress=False)
        cpu.append(time.process_time() - t)
    return {"setting": "index-1, compiled, BDF-5, rtol 1e-4, atol_v 1e-2", "cpu_s": min(cpu),
            "steps": int(r.stats["nsteps"])}


def floor(c: dict, u: dict, factorisations: float | None = None) -> float:
    """Lower bound (s) of a compiled Radau IIA run with counts ``c`` and unit costs ``u``.

    ``factorisations``: pairs of LU factorisations (real and complex); default scipy's, nlu / 2.
    """
    pairs = c["nlu"] / 2 if factorisations is None else factorisations
    newton = max(c["nfev"] - c["steps"], 0) / 3
    return (c["nfev"] * u["residual_s"] + c["njev"] * u["jacobian_s"]
            + pairs * (u["real_factorisation_s"] + u["complex_factorisation_s"])
            + newton * (u["real_solve_s"] + u["complex_solve_s"]) + c["steps"] * u["real_solve_s"])


def main(argv=None) -> dict:
    """Print and store the counts, unit costs and floors."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rtols", type=float, nargs="+", default=[1e-1, 3e-2, 1e-2, 3e-3])
    p.add_argument("--quick", action="store_true", help="rtol 1e-1 only; writes only with --json")
    p.add_argument("--json", default=None, help="default benchmarks/data/radau_floor.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.radau_floor", argv))
    scene = default_scene()
    model = build_model(scene)
    ref = references.pendulum_tip(scene)
    units = unit_costs(model)
    print({k: (f"{v * 1e6:.1f} us" if k.endswith("_s") else v) for k, v in units.items()})
    ours = ours_at_1e4(model)
    print(f"ours ({ours['setting']}): {ours['cpu_s'] * 1e3:.1f} ms, {ours['steps']} steps")
    rows = []
    for rtol in [1e-1] if args.quick else args.rtols:
        c = scipy_counts(model, rtol, ref)
        c["floor_s"] = floor(c, units)
        # a new Jacobian needs a new factorisation: one pair per Jacobian is the least there is
        # (Hairer's RADAU5 also keeps the LU while h changes little; scipy refactors instead)
        c["floor_one_lu_per_jacobian_s"] = floor(c, units, factorisations=c["njev"])
        rows.append(c)
        print(f"rtol {rtol:7.0e}  steps {c['steps']:4d}  nfev {c['nfev']:5d}  njev {c['njev']:3d}  "
              f"nlu {c['nlu']:4d}  error {c['error_m']:.2e} m  scipy {c['scipy_cpu_s']:.3f} s  "
              f"floor {c['floor_s'] * 1e3:.1f} ms, with one LU per Jacobian "
              f"{c['floor_one_lu_per_jacobian_s'] * 1e3:.1f} ms", flush=True)
    info = {"scene": "pendulum (default)", "unit_costs": units, "ours_near_1e-4_m": ours,
            "rows": rows}
    path = provenance.output(args.json, provenance.DATA / "radau_floor.json", args.quick)
    if path:
        provenance.write_json(path, info, prov, indent=2)
    return info


if __name__ == "__main__":
    main()
