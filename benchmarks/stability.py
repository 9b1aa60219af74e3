"""Stability on hard cases: stiff steel, long runs, fine meshes and a very slender beam.

Four studies (docs/verification.md, "Stability on hard cases"), each writing one CSV with the
provenance envelope as its header (:mod:`benchmarks.provenance`) to ``benchmarks/data/``:

- ``steel``: the steel pendulum (``examples/scenes/pendulum_steel.toml``, E = 2.1e11 Pa) at the
  default integrator settings and at BDF order 2 with a loose velocity tolerance; steps, error
  test failures, CPU, energy drift, constraint residual, tip against the rigid pendulum.
- ``drift``: energy drift and constraint residuals against rtol (1e-4 .. 1e-7) for the index-1
  form (with and without Baumgarte terms), GGL and the eliminated ODE, on the paper's g = 50 case
  (1 s) and on the default pendulum over 20 s.
- ``mesh``: the default pendulum with 12, 24, 48 and 96 elements; tip paths against the 96 mesh
  and the observed order.
- ``slender``: h/L = 1/500 (``examples/scenes/pendulum_slender.toml``) and h/L = 1/15, shear,
  shear_locking_free and cable elements, tip paths against the 48-element cable
  (curvature-thickness locking, and the element without it).

Every run is compiled (``solver.compiled = true``) after a warm-up run that puts the code in the
on-disk cache, so CPU times (``time.process_time``) exclude compilation.

    python -m benchmarks.stability [--only steel,drift,mesh,slender] [--quick] [--out DIR]

``--quick``: a reduced set of cases, to try the script; it writes only with ``--out``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import scipy.integrate

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.integrate import IntegrationError
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance

HERE = Path(__file__).resolve().parent
SCENES = HERE.parent / "examples" / "scenes"
# atol = ATOL_PER_RTOL rtol in the drift study: the states are O(0.1-1) (m, -, m/s), so rtol
# governs, as in benchmarks/work_precision.py and tests/integration/test_energy.py.
ATOL_PER_RTOL = 1e-2
RTOLS = (1e-4, 1e-5, 1e-6, 1e-7)
BAUMGARTE = 10.0  # 1/s, a correction rate far below the step rates (tests/integration)
# BDF order 2 with a loose velocity tolerance (docs/performance.md, "Stiffness"), at three
# position tolerances; "defaults" is the package default when this study was made (order 5,
# atol_v = atol, rtol 1e-6), written out so that a change of the defaults does not change it.
DEFAULTS = {"max_order": 5, "atol_v": 0.0, "rtol": 1e-6, "atol": 1e-8}
ORDER2 = {f"order 2, atol_v {av:g}, rtol {rt:g}": {"max_order": 2, "atol_v": av, "rtol": rt,
                                                   "atol": rt / 100}
          for av in (1e-4, 1e-5) for rt in (1e-6, 1e-7, 1e-8)}
CPU_NOTE = "time.process_time of simulate(), compiled, code taken from the on-disk cache"


def write_rows(name: str, study: str, rows: list[dict], prov: dict, out: Path | None) -> Path | None:
    """Write ``rows`` to <out>/<name>.csv under the envelope and the study's notes (floats to 4
    significant digits); nothing when ``out`` is None."""
    if out is None:
        return None
    return provenance.write_csv(out / f"{name}.csv", rows, prov, float_format=".4g", notes={
        "study": f"{study} (benchmarks.stability, docs/verification.md 'Stability on hard cases')",
        "cpu_s": CPU_NOTE})


def run(scene, form=None, **solver):
    """(Results, CPU s) of a compiled run of ``scene`` with ``solver`` fields replaced.

    A run that stops early returns the outputs it reached (``Results.failure`` says why). A
    warm-up run to the first output compiles the model first, so the timing excludes it.
    """
    s = replace(scene, solver=replace(scene.solver, compiled=True, max_steps=10_000_000,
                                      **solver))
    warm = replace(s, solver=replace(s.solver, t_end=s.solver.dt_out))
    simulate(warm, SolverOptions.of(warm, method=form), progress=False)
    t0 = time.process_time()
    try:
        r = simulate(s, SolverOptions.of(s, method=form), progress=False)
    except IntegrationError as err:  # keep what was reached; the row says where it stopped
        r = err.results
    return r, time.process_time() - t0


def measures(r, cpu: float) -> dict:
    """Cost and invariants of one run: steps, failures, CPU (s), energy drift (J), residuals.

    drift = max_t |E(t) - E(0)| (J) at the output times; drift_rel = drift / max_t |V| (the
    energy exchanged); C: max |C| (m); C_dot: max |v_root| (m/s), the pin's velocity residual.
    """
    E = r["energy_total"]
    drift = float(np.abs(E - E[0]).max())
    out = {"steps": r.stats["nsteps"], "error_test_failures": r.stats["netfails"],
           "jacobian_setups": r.stats["nlinsetups"], "cpu_s": cpu, "drift_J": drift,
           "drift_rel": drift / float(np.abs(r["energy_potential"]).max()),
           "failure": "" if r.failure is None else f"at t = {r['time'][-1]:g} s: {r.failure}"}
    if "constraint_residual" in r.names:
        out["max_C_m"] = float(r["constraint_residual"].max())
        out["max_C_dot_m_s"] = float(np.abs(r.v[:, :2]).max())
    stretch = [n for n in r.names if n.startswith("ry_norm_")]
    if stretch:
        out["max_ry_stretch"] = float(max(np.abs(r[n] - 1).max() for n in stretch))
    return out


def tip(r) -> np.ndarray:
    """(N, 2) tip positions (m)."""
    return np.column_stack([r["tip_x"], r["tip_y"]])


def distance(a: np.ndarray, b: np.ndarray) -> float:
    """max_t |a(t) - b(t)| (m) over the common output times."""
    n = min(len(a), len(b))
    return float(np.hypot(*(a[:n] - b[:n]).T).max())


def rigid_tip(scene, t) -> np.ndarray:
    """(N, 2) tip of the rigid pendulum with the beam's mass and pin inertia at times t (s).

    theta'' = m g (L/2) cos(theta) / I_pin, I_pin = m (L^2/3 + h^2/12) (the shear element's r_y
    carries the section's rotary inertia; tests/integration/test_rigid_limit.py).
    """
    b = scene.beam
    k = scene.gravity.g * (b.length / 2) / (b.length**2 / 3 + b.height**2 / 12)
    sol = scipy.integrate.solve_ivp(lambda _, y: [y[1], k * np.cos(y[0])], (0.0, t[-1]),
                                    [0.0, 0.0], t_eval=t, method="DOP853", rtol=1e-12,
                                    atol=1e-12)
    return b.length * np.column_stack([np.cos(sol.y[0]), -np.sin(sol.y[0])])


def study_steel(quick: bool, prov: dict, out: Path | None) -> list[dict]:
    """Steel pendulum, 12 shear elements: default settings against order 2 with atol_v."""
    scene = load_scene(SCENES / "pendulum_steel.toml")
    cases = [("defaults", DEFAULTS, 1.0, None)]
    cases += [(label, opts, 1.0, None) for label, opts in ORDER2.items()]
    cases += [("scene settings", {}, 1.0, "ggl"), ("scene settings", {}, 3.0, None)]
    if quick:
        cases = cases[1:2] + cases[3:4]
    rows, reference = [], None
    for label, opts, t_end, form in cases:
        r, cpu = run(scene, form=form, t_end=t_end, **opts)
        s = r.scene.solver
        row = {"case": label, "t_end_s": t_end, "form": r.stats["form"], "max_order": s.max_order,
               "rtol": s.rtol, "atol": s.atol, "atol_v": s.atol_v, **measures(r, cpu),
               "tip_vs_rigid_m": distance(tip(r), rigid_tip(scene, r["time"]))}
        if label == "defaults":
            reference = tip(r)
        row["tip_vs_defaults_m"] = distance(tip(r), reference) if reference is not None else ""
        rows.append(row)
        print(row, flush=True)
    write_rows("stability_steel", "steel pendulum, 12 shear elements", rows, prov, out)
    return rows


def study_drift(quick: bool, prov: dict, out: Path | None) -> list[dict]:
    """Energy drift and constraint residuals against rtol, per DAE form, g = 50 (1 s) and 20 s."""
    scenes = {"pendulum_g50 (1 s)": load_scene(SCENES / "pendulum_g50.toml"),
              "pendulum (20 s)": load_scene(None, overrides=["solver.t_end=20"])}
    methods = {"index1": ("index1", 0.0), f"index1 + Baumgarte {BAUMGARTE:g}/s":
               ("index1", BAUMGARTE), "ggl": ("ggl", 0.0), "eliminate": ("eliminate", 0.0)}
    rtols = RTOLS[:2] if quick else RTOLS
    rows = []
    for name, scene in scenes.items():
        if quick:
            scene = replace(scene, solver=replace(scene.solver, t_end=min(scene.solver.t_end, 2.0)))
        for method, (form, alpha) in methods.items():
            for rtol in rtols:
                r, cpu = run(scene, form=form, rtol=rtol, atol=ATOL_PER_RTOL * rtol,
                             baumgarte=alpha)
                row = {"scene": name, "method": method, "rtol": rtol, **measures(r, cpu),
                       "tip_end_x_m": float(r["tip_x"][-1]), "tip_end_y_m": float(r["tip_y"][-1])}
                rows.append(row)
                print(row, flush=True)
    write_rows("stability_drift", "energy drift and constraint residual against rtol", rows, prov,
               out)
    return rows


def study_mesh(quick: bool, prov: dict, out: Path | None) -> list[dict]:
    """The default pendulum with 12 .. 96 elements (1 s): cost, drift, tip against 96 elements."""
    meshes = (12, 24, 48) if quick else (12, 24, 48, 96)
    runs = {}
    for n in meshes:
        scene = load_scene(None, overrides=[f"beam.elements={n}", "outputs.ry_norm_at=[]"])
        runs[n] = run(scene, rtol=DEFAULTS["rtol"], atol=DEFAULTS["atol"])
    finest = meshes[-1]
    rows = []
    for n in meshes:
        r, cpu = runs[n]
        row = {"elements": n, "coordinates": r.e.shape[1], **measures(r, cpu),
               f"tip_vs_{finest}_m": distance(tip(r), tip(runs[finest][0]))}
        rows.append(row)
        print(row, flush=True)
    d = [row[f"tip_vs_{finest}_m"] for row in rows]
    for i in range(len(meshes) - 2):  # (u_n - u_4n) / (u_2n - u_4n) = 2^p + 1 on n, 2n, 4n = finest
        if meshes[i + 2] == finest:
            rows[i]["observed_order"] = float(np.log2(d[i] / d[i + 1] - 1.0))
    for row in rows:
        row.setdefault("observed_order", "")
    write_rows("stability_mesh", "default pendulum, 12 to 96 shear elements, 1 s", rows, prov, out)
    return rows


def study_slender(quick: bool, prov: dict, out: Path | None) -> list[dict]:
    """h/L = 1/500 and 1/15 (svk_split, same bending group): shear, shear_locking_free and cable
    against 48 cables."""
    slender = load_scene(SCENES / "pendulum_slender.toml", overrides=["outputs.ry_norm_at=[]"])
    thick = load_scene(None, overrides=["material.law=svk_split", "outputs.ry_norm_at=[]",
                                        f"solver.rtol={DEFAULTS['rtol']}",
                                        f"solver.atol={DEFAULTS['atol']}"])
    meshes = (12, 24) if quick else (12, 24, 48)
    rows = []
    for name, base in {"h/L = 1/500": slender, "h/L = 1/15": thick}.items():
        # the cables (the reference) at the defaults; the shear element at the scene's settings,
        # and once at the defaults to measure what those settings cost in accuracy
        cases = ([("cable", n, "defaults") for n in meshes] + [("shear", n, "scene") for n in meshes]
                 + [("shear_locking_free", n, "scene") for n in meshes])
        if name == "h/L = 1/500" and not quick:
            cases.append(("shear", meshes[0], "defaults"))
        runs = []
        for element, n, settings in cases:
            s = replace(base, beam=replace(base.beam, element=element, elements=n))
            opts = DEFAULTS if settings == "defaults" else {}
            runs.append((element, n, settings, *run(s, **opts)))
        finest = {(el, st): tip(r) for el, n, st, r, _ in runs if n == meshes[-1]}
        scene_12 = tip(runs[len(meshes)][3])  # the coarsest shear mesh at the scene's settings
        for element, n, settings, r, cpu in runs:
            s = r.scene.solver
            row = {"beam": name, "element": element, "elements": n, "settings": settings,
                   "max_order": s.max_order, "rtol": s.rtol, "atol_v": s.atol_v,
                   **measures(r, cpu),
                   "tip_vs_finest_cable_m": distance(tip(r), finest["cable", "defaults"]),
                   "tip_vs_finest_same_element_m": distance(
                       tip(r), finest[element, "defaults" if element == "cable" else "scene"]),
                   "tip_vs_scene_settings_m": (distance(tip(r), scene_12)
                                               if (element, settings) == ("shear", "defaults")
                                               else "")}
            rows.append(row)
            print(row, flush=True)
    write_rows("stability_slender", "slender beam h/L = 1/500 against h/L = 1/15", rows, prov,
               out)
    return rows


STUDIES = {"steel": study_steel, "drift": study_drift, "mesh": study_mesh,
           "slender": study_slender}


def main(argv=None) -> dict:
    """Run the chosen studies (default: all) and write their CSV files; returns rows by study."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", default=",".join(STUDIES), help="comma-separated studies")
    p.add_argument("--quick", action="store_true",
                   help="a reduced set, to try the script; writes only with --out")
    p.add_argument("--out", default=None, help="folder of the CSV files (default benchmarks/data)")
    args = p.parse_args(argv)
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = sorted(set(names) - set(STUDIES))
    if unknown:
        p.error(f"unknown studies {unknown}; choose from {sorted(STUDIES)}")
    prov = provenance.envelope(provenance.command("benchmarks.stability", argv))
    out = provenance.output(args.out, provenance.DATA, args.quick)
    return {n: STUDIES[n](args.quick, prov, out) for n in names}


if __name__ == "__main__":
    main()
