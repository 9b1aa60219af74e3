"""Flexible slider-crank: mesh convergence of the rod's mid-span deflection, shear vs cable.

::

    centre o--a--o==================o slider      a = 0.15 m, l = 0.30 m, 8 mm x 8 mm steel,
         (0, 0)  crank tip   rod     (y = 0)      crank 0 -> 150 rad/s in 0.05 s, t_end 0.2 s

The scene is ``examples/scenes/slider_crank.toml`` (Simeon 1996 / IVP Test Set data, massless
slider, start from rest). Parts:

1. ``mesh``: shear (law svk_split) and cable elements on several meshes; max over time of
   |w - w_ref| with w the ``midspan_deflection`` and w_ref the finest cable run;
2. ``estimate``: the quasi-static Euler-Bernoulli estimate of the mid-span deflection
   (:func:`quasi_static_midspan`) against the finest cable run;
3. ``rigid``: the slider position against the rigid kinematics for E, 10 E, 100 E (cable, 4
   elements), whose difference must fall like 1/E;
4. ``forms``: the index-1 form (IDAS) against the eliminated one (CVODES) on the cable, 4 elements:
   the constraint drift and the deflection difference;
5. ``power``: the crank's work int M omega dt against the change of T + U on the finest run.

    python -m benchmarks.slider_crank [--parts mesh estimate rigid forms power] [--quick] [--out DIR]

About 9 minutes on two shared cores (4 minutes of CPU). It prints Markdown tables
(``docs/verification.md``, "Flexible slider-crank", quotes them) and writes
``benchmarks/data/slider_crank_convergence.csv`` and ``benchmarks/data/slider_crank_deflection.csv``
(``--out DIR``: into DIR). ``--quick``: the meshes of :data:`QUICK_MESHES`; writes only with
``--out``. The closed forms are the tests' own, ``tests/integration/slider_crank_references.py``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.integrate import cumulative_trapezoid

from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance
from tests.integration.slider_crank_references import (crank_motion, quasi_static_midspan,
                                                       rigid_slider_crank)

SCENE = provenance.ROOT / "examples" / "scenes" / "slider_crank.toml"
MESHES = {"shear": (2, 4, 8, 16), "cable": (2, 4, 8, 16, 32)}
QUICK_MESHES = {"shear": (2, 4), "cable": (2, 4, 8)}
FULL_SPEED = 0.05  # s: the end of the ramp; the estimate is compared after it


def run(*overrides: str):
    """Results of the slider-crank scene with ``overrides``, and its CPU time (s)."""
    scene = load_scene(SCENE, overrides=list(overrides))
    res = simulate(scene, progress=False)
    return scene, res, res.stats["cpu_time"] - res.stats["build_cpu_time"]


def geometry(scene) -> dict:
    """Crank, rod and section data of a scene (SI)."""
    crank = scene.joints[0]
    b, m = scene.beam, scene.material
    return {"a": crank.length, "l": b.length, "speed": crank.speed, "ramp_time": crank.ramp_time,
            "E": m.E, "I": b.width * b.height**3 / 12, "rho_A": m.rho * b.width * b.height}


def mesh_part(meshes_of: dict = MESHES) -> tuple[list[dict], dict]:
    """Every mesh of ``meshes_of`` (element: meshes); returns the table rows and the runs by
    (element, n), against the finest cable mesh."""
    runs = {}
    for element, meshes in meshes_of.items():
        for n in meshes:
            _, res, cpu = run(f"beam.element={element}", f"beam.elements={n}")
            runs[(element, n)] = (res, cpu)
            print(f"  {element} {n}: {cpu:.1f} s", flush=True)
    ref = runs[("cable", meshes_of["cable"][-1])][0]["midspan_deflection"]
    peak = np.abs(ref).max()
    rows = []
    for (element, n), (res, cpu) in runs.items():
        w = res["midspan_deflection"]
        rows.append({"element": element, "elements": n, "max_abs_w_m": np.abs(w).max(),
                     "max_diff_m": np.abs(w - ref).max(),
                     "max_diff_rel": np.abs(w - ref).max() / peak,
                     "max_residual_m": res["constraint_residual"].max(),
                     "steps": res.stats["nsteps"], "cpu_s": cpu})
    print("\n| element | n | max abs w (mm) | max abs(w - w_ref) (mm) | / peak | steps | CPU (s) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['element']} | {r['elements']} | {1e3 * r['max_abs_w_m']:.5f} | "
              f"{1e3 * r['max_diff_m']:.2e} | {r['max_diff_rel']:.2e} | {r['steps']} | "
              f"{r['cpu_s']:.1f} |")
    return rows, runs


def estimate_part(scene, res) -> np.ndarray:
    """The quasi-static estimate along the run ``res``; prints its distance after the ramp."""
    t, w = res["time"], res["midspan_deflection"]
    w_qs = quasi_static_midspan(t, **geometry(scene))
    late = t >= FULL_SPEED
    diff = np.abs(w - w_qs)[late].max()
    print(f"\nquasi-static estimate: max abs w_qs = {1e3 * np.abs(w_qs).max():.5f} mm, "
          f"max abs(w - w_qs) for t >= {FULL_SPEED} s = {1e3 * diff:.4f} mm "
          f"({diff / np.abs(w_qs).max():.3f} of the peak)")
    return w_qs


def rigid_part() -> list[dict]:
    """Slider position against the rigid kinematics for stiffer and stiffer rods (cable, 4 el)."""
    rows = []
    print("\n| E (Pa) | max abs(x_B - x_rigid) (m) | ratio | CPU (s) |\n|---|---|---|---|")
    for factor in (1, 10, 100):
        scene, res, cpu = run("beam.element=cable", "beam.elements=4",
                              f"material.E={2.0e11 * factor}")
        x = rigid_slider_crank(res["time"], **_kin(scene))["B"][:, 0]
        err = np.abs(res["tip_x"] - x).max()
        ratio = rows[-1]["max_err_m"] / err if rows else float("nan")
        rows.append({"E_Pa": scene.material.E, "max_err_m": err, "cpu_s": cpu})
        print(f"| {scene.material.E:.1e} | {err:.3e} | {ratio:.2f} | {cpu:.1f} |")
    return rows


def _kin(scene) -> dict:
    g = geometry(scene)
    return {k: g[k] for k in ("a", "l", "speed", "ramp_time")}


def forms_part() -> None:
    """Index-1 (IDAS, order 2, atol_v 1e-4) against eliminated (CVODES) on the cable, 4 el."""
    base = ("beam.element=cable", "beam.elements=4")
    _, elim, cpu_e = run(*base)
    _, idx1, cpu_i = run(*base, "solver.method=index1", "solver.atol=1e-8", "solver.atol_v=1e-4")
    dw = np.abs(elim["midspan_deflection"] - idx1["midspan_deflection"]).max()
    print(f"\nforms (cable, 4 el): eliminated residual {elim['constraint_residual'].max():.1e} m, "
          f"{cpu_e:.1f} s; index1 residual {idx1['constraint_residual'].max():.2e} m, "
          f"{cpu_i:.1f} s; max abs dw = {dw:.2e} m")


def power_part(scene, res) -> None:
    """Work of the crank drive against the change of T + U (no gravity, no damping)."""
    t = res["time"]
    _, omega, _ = crank_motion(t, scene.joints[0].speed, scene.joints[0].ramp_time)
    work = cumulative_trapezoid(res["crank_m"] * omega, t, initial=0.0)
    change = res["energy_total"] - res["energy_total"][0]
    print(f"\npower: max abs(W - dE) = {np.abs(work - change).max():.3e} J, "
          f"max abs dE = {np.abs(change).max():.3f} J (trapezoid rule at dt_out)")


def write_csv(rows: list[dict], runs: dict, w_qs: np.ndarray | None, prov: dict, out: Path,
              meshes_of: dict = MESHES) -> None:
    """The convergence table and the deflection curves into ``out``, under the envelope."""
    scene = {"scene": "examples/scenes/slider_crank.toml (solver as shipped: eliminate, "
                      "max_order 2, rtol 1e-6, atol 1e-6)"}
    provenance.write_csv(out / "slider_crank_convergence.csv", rows, prov, notes={
        **scene, "w_ref": "cable, finest mesh; diff = max over t of abs(w - w_ref)"})
    fine_s = runs[("shear", meshes_of["shear"][-1])][0]
    fine_c = runs[("cable", meshes_of["cable"][-1])][0]
    cols = {"time_s": fine_c["time"], "w_cable_m": fine_c["midspan_deflection"],
            "w_shear_m": fine_s["midspan_deflection"], "tip_x_m": fine_c["tip_x"]}
    if w_qs is not None:
        cols["w_quasi_static_m"] = w_qs
    provenance.write_csv(
        out / "slider_crank_deflection.csv", [dict(zip(cols, row)) for row in zip(*cols.values())],
        prov, float_format=".9g", notes={
            **scene, "w_cable": f"{meshes_of['cable'][-1]} cable elements",
            "w_shear": f"{meshes_of['shear'][-1]} shear elements",
            "w_quasi_static": "tests.integration.slider_crank_references.quasi_static_midspan"})


def main(argv=None) -> None:
    """Run the parts named on the command line and print their tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="+", default=["mesh", "estimate", "rigid", "forms",
                                                       "power"])
    parser.add_argument("--quick", action="store_true", help="coarse meshes only")
    parser.add_argument("--out", default=None, help="folder of the CSV files (default benchmarks/data)")
    args = parser.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.slider_crank", argv))
    meshes_of = QUICK_MESHES if args.quick else MESHES
    w_qs = None
    if {"mesh", "estimate", "power"} & set(args.parts):
        rows, runs = mesh_part(meshes_of)
        scene = load_scene(SCENE, overrides=["beam.element=cable"])
        fine = runs[("cable", meshes_of["cable"][-1])][0]
        if "estimate" in args.parts:
            w_qs = estimate_part(scene, fine)
        if "power" in args.parts:
            power_part(scene, fine)
        out = provenance.output(args.out, provenance.DATA, args.quick)
        if out:
            write_csv(rows, runs, w_qs, prov, out, meshes_of)
    if "rigid" in args.parts:
        rigid_part()
    if "forms" in args.parts:
        forms_part()


if __name__ == "__main__":
    main()
