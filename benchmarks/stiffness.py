"""Integrator settings against the stiff axial and cross-section modes.

The shear-deformable element's thickness and shear modes (and every element's axial modes) are
far stiffer than bending. BDF orders above 2 are not A-stable: with weakly damped eigenvalues
near the imaginary axis they must resolve the stiff vibration, and a velocity error test on that
vibration (large velocity, tiny displacement) does the same at any order. This study varies the
maximum BDF order and the velocity tolerance ``atol_v`` for the default pendulum and a steel
pendulum and measures CPU time, steps and the tip error against a tight reference.

    python -m benchmarks.stiffness [--elements 6] [--t-end 1.0] [--quick] [--json FILE]

Writes ``benchmarks/data/stiffness.json``. ``--quick``: two settings; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance

MATERIALS = {"pendulum (E = 0.7 MPa)": [], "steel (E = 210 GPa)": ["material.E=2.1e11",
                                                                    "material.rho=7850"]}


def scene_of(material_overrides, elements, t_end):
    """The pendulum with the given material, mesh and end time, no extra outputs."""
    return load_scene(None, overrides=[*material_overrides, f"beam.elements={elements}",
                                       "outputs.ry_norm_at=[]", f"solver.t_end={t_end}",
                                       "solver.max_steps=5000000"])


def run(scene, **solver):
    """(tip positions (N, 2) in m, CPU s, steps) for solver settings."""
    s = replace(scene, solver=replace(scene.solver, **solver))
    t0 = time.process_time()
    r = simulate(s)
    return np.column_stack([r["tip_x"], r["tip_y"]]), time.process_time() - t0, r.stats["nsteps"]


def main(argv=None) -> list[dict]:
    """Run the study; print a Markdown table and write benchmarks/data/stiffness.json."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--elements", type=int, default=6)
    p.add_argument("--t-end", type=float, default=1.0)
    p.add_argument("--quick", action="store_true", help="two settings; writes only with --json")
    p.add_argument("--json", default=None, help="default benchmarks/data/stiffness.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.stiffness", argv))
    settings = [(5, 0.0), (2, 0.0), (5, 1e-2), (3, 1e-2), (2, 1e-4), (2, 1e-2), (2, 1e-1)]
    if args.quick:
        settings = [(5, 0.0), (2, 1e-2)]
    rows = []
    print("| material | max order | atol_v (m/s) | CPU (s) | steps | tip error (m) |\n|---|---|---|---|---|---|")
    for name, overrides in MATERIALS.items():
        scene = scene_of(overrides, args.elements, args.t_end)
        ref, ref_cpu, ref_steps = run(scene, rtol=1e-9, atol=1e-11, max_order=5)
        check, _, _ = run(scene, rtol=5e-10, atol=5e-12, max_order=5)
        halving = float(np.hypot(*(ref - check).T).max())
        print(f"| {name} | reference 5, rtol 1e-9 | - | {ref_cpu:.2f} | {ref_steps} | "
              f"halving check {halving:.1e} |", flush=True)
        for order, atol_v in settings:
            tip, cpu, steps = run(scene, max_order=order, atol_v=atol_v)
            err = float(np.hypot(*(tip - ref).T).max())
            rows.append({"material": name, "max_order": order, "atol_v": atol_v, "cpu_s": cpu,
                         "steps": steps, "error_m": err, "reference_halving_m": halving})
            print(f"| {name} | {order} | {atol_v:g} | {cpu:.2f} | {steps} | {err:.2e} |", flush=True)
    path = provenance.output(args.json, provenance.DATA / "stiffness.json", args.quick)
    if path:
        provenance.write_json(path, {"elements": args.elements, "t_end": args.t_end, "rtol": 1e-6,
                                     "atol": 1e-8, "rows": rows}, prov, indent=2)
    return rows


if __name__ == "__main__":
    main()
