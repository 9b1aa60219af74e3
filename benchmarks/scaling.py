"""Cost against mesh size: CPU per simulated second, build and compile time, 6 to 96 elements.

The default pendulum (shear element) integrated over [0, t_end] with IDAS on the index-1 DAE at
rtol 1e-6, atol 1e-8 (pinned: the tolerances of docs/performance.md's scaling table, the
defaults before 2026-12-17; a tip error near 1e-6 m at 12 elements, see work_precision.py), with and without compiled model code.
Reports per mesh: coordinates, model build (s), compile (s, first run; the cache makes later
runs free), CPU per simulated second (s/s), steps, and CPU per step (ms).

    python -m benchmarks.scaling [--t-end 0.5] [--elements 6 12 24 48 96] [--no-compile] [--json F]
    python -m benchmarks.scaling --error-target 1e-4 [--t-end 0.3]
    python -m benchmarks.scaling --quick    # 6 and 12 elements, t_end 0.1 s

Writes ``benchmarks/data/scaling.json``. ``--error-target E``: instead, per mesh, the cheapest
of ``CANDIDATES`` (compiled) whose tip error against a converged run of the same mesh
(``REFERENCE``) is at most E (m), as CPU per simulated second; written to
``benchmarks/data/scaling_error_target.json``. ``--quick`` writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance


def measure(n: int, t_end: float, compiled: bool) -> dict:
    """One mesh size: build, (compile), integrate."""
    scene = load_scene(None, overrides=["solver.rtol=1e-6", "solver.atol=1e-8",
                                        f"beam.elements={n}", "outputs.ry_norm_at=[]",
                                        f"solver.t_end={t_end}"])
    t0 = time.perf_counter()
    model = build_model(scene)
    build = time.perf_counter() - t0
    compile_s = 0.0
    if compiled:  # first call compiles into the cache, the timed one loads from it
        t0 = time.perf_counter()
        simulate(scene, SolverOptions.of(scene, compiled=True), model=model)
        compile_s = time.perf_counter() - t0
    r = simulate(scene, SolverOptions.of(scene, compiled=compiled), model=model)
    cpu = r.stats["cpu_time"]
    return {"elements": n, "coordinates": model.beam.n, "compiled": compiled, "build_s": build,
            "first_run_s": compile_s, "cpu_per_sim_s": cpu / t_end, "steps": r.stats["nsteps"],
            "cpu_per_step_ms": 1e3 * cpu / max(1, r.stats["nsteps"])}


REFERENCE = {"rtol": 1e-10, "atol": 1e-11}  # checked per mesh against rtol 1e-9 (in the JSON)
CANDIDATES = [  # solver settings tried at a fixed error target, all compiled
    *({"rtol": r, "atol": r / 100} for r in (1e-3, 1e-4, 1e-5, 1e-6)),  # BDF-5
    *({"rtol": r, "atol": r / 100, "max_order": 2, "atol_v": 1e-3} for r in (1e-3, 1e-4, 1e-5)),
]


def at_error_target(n: int, t_end: float, target: float) -> dict:
    """Cheapest compiled candidate of mesh ``n`` with tip error <= target (m) over [0, t_end]."""
    base = load_scene(None, overrides=[f"beam.elements={n}", "outputs.ry_norm_at=[]",
                                       f"solver.t_end={t_end}", "solver.max_steps=10000000"])

    def run(**solver):
        from dataclasses import replace

        scene = replace(base, solver=replace(base.solver, **solver))
        r = simulate(scene, SolverOptions.of(scene, compiled=True),
                     model=model)  # warm: the libraries are loaded
        return r, r.stats["cpu_time"]

    model = build_model(base)
    ref, _ = run(**REFERENCE)
    check, _ = run(rtol=1e-9, atol=1e-10)

    def error(r):
        return float(np.hypot(r["tip_x"] - ref["tip_x"], r["tip_y"] - ref["tip_y"]).max())

    tried = []
    for c in CANDIDATES:
        r, cpu = run(**c)
        tried.append({**c, "error_m": error(r), "cpu_s": min(cpu, run(**c)[1]),
                      "steps": r.stats["nsteps"]})
    ok = [t for t in tried if t["error_m"] <= target]
    best = min(ok, key=lambda t: t["cpu_s"]) if ok else None
    return {"elements": n, "coordinates": model.beam.n, "reference_check_m": error(check),
            "best": best, "cpu_per_sim_s": best["cpu_s"] / t_end if best else None, "tried": tried}


def main(argv=None) -> list[dict]:
    """Print a Markdown table; write benchmarks/data/scaling.json."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--t-end", type=float, default=None, help="s (default 0.5, quick 0.1)")
    p.add_argument("--elements", type=int, nargs="*", default=None,
                   help="meshes (default 6 12 24 48 96, quick 6 12)")
    p.add_argument("--no-compile", action="store_true")
    p.add_argument("--error-target", type=float, default=None, metavar="E",
                   help="cost at a fixed tip error E (m) instead of a fixed tolerance")
    p.add_argument("--quick", action="store_true", help="6 and 12 elements, t_end 0.1 s")
    p.add_argument("--json", default=None, help="default benchmarks/data/scaling.json "
                   "(scaling_error_target.json with --error-target)")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.scaling", argv))
    args.t_end = args.t_end or (0.1 if args.quick else 0.5)
    args.elements = args.elements or ([6, 12] if args.quick else [6, 12, 24, 48, 96])
    os.environ.setdefault("ANCF_CACHE_DIR", tempfile.mkdtemp(prefix="ancf_scaling_cache_"))
    if args.error_target:
        rows = []
        print("| elements | coordinates | cheapest setting within the target | error (m) | steps | "
              "CPU per simulated s | reference check (m) |\n|---|---|---|---|---|---|---|")
        for n in args.elements:
            r = at_error_target(n, args.t_end, args.error_target)
            rows.append(r)
            b = r["best"] or {}
            setting = ", ".join(f"{k} {v:g}" for k, v in b.items()
                                if k not in ("error_m", "cpu_s", "steps"))
            print(f"| {n} | {r['coordinates']} | {setting or 'none'} | {b.get('error_m', float('nan')):.1e} "
                  f"| {b.get('steps', '-')} | {r['cpu_per_sim_s'] or float('nan'):.3f} | "
                  f"{r['reference_check_m']:.1e} |", flush=True)
        path = provenance.output(args.json, provenance.DATA / "scaling_error_target.json", args.quick)
        if path:
            provenance.write_json(path, {"t_end": args.t_end, "target_m": args.error_target,
                                         "rows": rows}, prov, indent=2)
        return rows
    rows = []
    print("| elements | coordinates | compiled | build (s) | first run incl. compile (s) | "
          "CPU per simulated s | steps | CPU per step (ms) |\n|---|---|---|---|---|---|---|---|")
    for n in args.elements:
        for compiled in (False,) if args.no_compile else (False, True):
            r = measure(n, args.t_end, compiled)
            rows.append(r)
            print(f"| {n} | {r['coordinates']} | {'yes' if compiled else 'no'} | {r['build_s']:.2f} | "
                  f"{r['first_run_s']:.1f} | {r['cpu_per_sim_s']:.3f} | {r['steps']} | "
                  f"{r['cpu_per_step_ms']:.3f} |", flush=True)
    path = provenance.output(args.json, provenance.DATA / "scaling.json", args.quick)
    if path:
        provenance.write_json(path, {"t_end": args.t_end, "rows": rows}, prov, indent=2)
    return rows


if __name__ == "__main__":
    main()
