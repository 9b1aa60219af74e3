"""Peer comparison: Exudyn's planar ANCF cable (ObjectANCFCable2D) against our cable element.

::

    pin  o=====================================o  tip     L = 1.2 m, b x h = 0.02 m x 0.08 m,
       root (0, 0)    12 cable elements                    E = 0.7 MPa, rho = 5540 kg/m^3,
                      g = 9.81 m/s^2 along -y              released from rest, t in [0, 1] s

The same run times, side by side, on the scene ``examples/scenes/pendulum_cable.toml``:

* Exudyn: ``ObjectANCFCable2D`` elements from ``exudyn.beams.GenerateBeamElementsAlongLine``,
  node 0 pinned in position (two ``CoordinateConstraint``), gravity as a mass-proportional load,
  ``SolveDynamic`` with generalized-alpha (spectral radius ``SPECTRAL_RADIUS``, index-3
  constraints, modified Newton) at the fixed steps ``STEPS``; the tip recorded by a node sensor
  (``storeInternal``) every 0.01 s. CPU: ``SolveDynamic`` only; building and ``Assemble`` apart.
* ours: ``simulate`` on the index-1 DAE (IDAS) at ``RTOLS`` (atol = rtol / 100), interpreted and
  compiled (cached on disk; one warm-up call first). CPU: the ``simulate`` call (integrator set-up,
  IDAS, outputs); ``build_model`` apart. Also our cable with ``BDF2_SOLVER`` (BDF order <= 2,
  velocities to 1e-3 m/s absolute) at ``BDF2_RTOLS``.

Each code's error is the largest tip distance (m) over the output times 0, 0.01, ..., 1 s from its
OWN converged reference (Exudyn: step ``H_REF``, checked against 2 ``H_REF``; ours: IDAS at
``REF_TOL``, checked against ``CHECK_TOL``): the two elements use different strain measures
(checked on the installed binary by :func:`exudyn_strain_measures`), and their difference is the
model difference. The shear element (default scene) against the cable checks the paper's claim
that the shear-deformable model is twice as fast. CPU time is ``time.process_time`` (the minimum
over ``--repeats`` interleaved rounds).

    python -m benchmarks.exudyn_peer [--quick] [--repeats 3] [--json FILE] [--figure FILE]

Exudyn is the optional extra ``bench``; only this script imports it.
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance
from benchmarks.exudyn_model import OUT_TIMES, SPECTRAL_RADIUS, exudyn_strain_measures, run_exudyn
from benchmarks.pareto import best_of, cpu_at_error

ROOT = Path(__file__).resolve().parents[1]
CABLE_SCENE = ROOT / "examples" / "scenes" / "pendulum_cable.toml"
JSON_OUT = ROOT / "benchmarks" / "data" / "exudyn_peer.json"
FIGURE_OUT = ROOT / "docs" / "figures" / "exudyn_peer.png"
# s, Exudyn's fixed steps; each divides the output step 0.01 s (the sensor checks it). 1/300 and
# 2.5e-3 added on 2026-12-17: they bracket Exudyn's 1 mm (1.05e-3 and 6.6e-4 m), so that its
# fastest step at 1 mm is measured, not interpolated between 5e-3 and 2e-3.
STEPS = (1e-2, 5e-3, 1 / 300, 2.5e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
H_REF = 1e-5  # s; generalized alpha is 2nd order: error of the reference ~ (H_REF/1e-4)^2 * e(1e-4)
# 1e-3 .. 1e-8 as asked; 1e-2, 3e-3 and 3e-4 added because IDAS's tip error is already ~1e-5 m
# at rtol 1e-3, so that 1 mm (and 1e-4 m for the shear element) lies inside the measured range.
RTOLS = (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
# Our cable with BDF order <= 2 and velocities held to 1e-3 m/s absolute (the counterpart of
# Exudyn's damped second-order method: it steps over the undamped fast vibrations); it reaches
# 1 mm near rtol 5e-4 (docs/performance.md, loose tolerances).
BDF2_SOLVER = {"max_order": 2, "atol_v": 1e-3}
BDF2_RTOLS = (3e-3, 1e-3, 5e-4, 3e-4, 1e-4, 3e-5, 1e-5)
# The same with atol = rtol (m): the positions are O(1 m), so their absolute tolerance need not be
# 100x tighter than the relative one; a sweep (docs/performance_peer.md) found it ~10 % cheaper
# at 1 mm. Compiled only: interpreted, BDF-2 is slower at every tolerance.
BDF2_EQUAL_RTOLS = (1e-3, 7e-4, 5e-4, 3e-4, 2e-4)
# (rtol, atol) of our references: rtol 1e-11 stops in IDACalcIC (IDA_LINESEARCH_FAIL or
# IDA_CONV_FAIL) for the cable with atol 1e-13 and 1e-12; since IDACalcIC's trial step is 1 ms
# (ancf_core/engine/integrate.py) atol 1e-12 fails at t = 0 too (IDA_CONV_FAIL), so atol = rtol / 10.
REF_TOL, CHECK_TOL = (1e-10, 1e-11), (1e-9, 1e-10)
TARGETS = (1e-3, 1e-4)  # m, error levels for "equal accuracy" (shear against cable)
LEVELS = (1e-3, 1e-4, 1e-5, 1e-6)  # m, error levels of the peer comparison


# ------------------------------------------------------------------------------------- our side
def with_tolerance(scene, rtol: float, atol: float | None = None, **solver):
    """``scene`` with IDAS ``rtol`` and ``atol`` (default rtol / 100) (m, m/s), other ``solver`` keys."""
    atol = rtol / 100 if atol is None else atol
    return replace(scene, solver=replace(scene.solver, rtol=rtol, atol=atol, **solver))


def tip(results) -> np.ndarray:
    """(N, 2) tip positions (m)."""
    return np.column_stack([results["tip_x"], results["tip_y"]])


def run_ours(scene, rtol: float, compiled: bool, atol: float | None = None, **solver) -> dict:
    """One run of ``simulate`` (index-1, IDAS): CPU times (s), steps and the tip (N, 2) (m)."""
    s = with_tolerance(scene, rtol, atol, **solver)
    c0 = time.process_time()
    model = build_model(s)
    setup = time.process_time() - c0
    child0, w0, c1 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter(), time.process_time()
    r = simulate(s, SolverOptions.of(s, method="index1", compiled=compiled),
                 model=model, progress=False)
    cpu, wall = time.process_time() - c1, time.perf_counter() - w0
    child1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"cpu_s": cpu, "setup_cpu_s": setup, "wall_s": wall,
            "idas_cpu_s": r.stats["cpu_time"] - r.stats["build_cpu_time"],
            "child_cpu_s": (child1.ru_utime + child1.ru_stime) - (child0.ru_utime + child0.ru_stime),
            "steps": int(r.stats["nsteps"]), "tip": tip(r)}


def max_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance (m) between two (N, 2) tip trajectories."""
    return float(np.hypot(*(a - b).T).max())


# ------------------------------------------------------------------------------------- analysis
def one_round(scenes: dict, rtols, steps, bdf2_rtols=BDF2_RTOLS) -> dict[str, list[dict]]:
    """Every setting once: {series: [rows]}, Exudyn and ours interleaved per round."""
    series = {"Exudyn gen.-alpha": [dict(run_exudyn(scenes["cable"], h), setting=f"h={h:g}")
                                    for h in steps]}
    for element in ("cable", "shear"):
        for compiled in (False, True):
            label = f"ours {element}, {'compiled' if compiled else 'interpreted'}"
            series[label] = [dict(run_ours(scenes[element], rtol, compiled), setting=f"rtol={rtol:g}")
                             for rtol in rtols]
    for compiled in (False, True):
        label = f"ours cable, {'compiled' if compiled else 'interpreted'}, BDF-2"
        series[label] = [dict(run_ours(scenes["cable"], rtol, compiled, **BDF2_SOLVER),
                              setting=f"rtol={rtol:g}") for rtol in bdf2_rtols]
    series["ours cable, compiled, BDF-2, atol = rtol"] = [
        dict(run_ours(scenes["cable"], rtol, True, rtol, **BDF2_SOLVER), setting=f"rtol={rtol:g}")
        for rtol in (bdf2_rtols if bdf2_rtols != BDF2_RTOLS else BDF2_EQUAL_RTOLS)]
    return series


def references(scenes: dict, quick: bool) -> dict:
    """Converged tips of each model with their halving checks (m)."""
    h_ref = 1e-4 if quick else H_REF
    a, b = run_exudyn(scenes["cable"], h_ref), run_exudyn(scenes["cable"], 2 * h_ref)
    refs = {"exudyn": {"tip": a["tip"], "setting": f"h={h_ref:g}", "check": f"h={2 * h_ref:g}",
                       "check_difference_m": max_distance(a["tip"], b["tip"])}}
    for element in ("cable", "shear"):
        a, b = (run_ours(scenes[element], rtol, True, atol) for rtol, atol in (REF_TOL, CHECK_TOL))
        refs[element] = {"tip": a["tip"], "setting": "rtol={:g}, atol={:g}".format(*REF_TOL),
                         "check": "rtol={:g}, atol={:g}".format(*CHECK_TOL),
                         "check_difference_m": max_distance(a["tip"], b["tip"])}
    return refs


def options_probe(scene, ref: np.ndarray, h: float = 1e-3, repeats: int = 3) -> list[dict]:
    """Exudyn's solver options at one step (s): CPU (min over repeats) and error (m)."""
    variants = {"default options, EXUdense": {"linear": "EXUdense"},
                "EigenSparse (used)": {}, "EigenDense": {"linear": "EigenDense"},
                "full Newton": {"modified_newton": False},
                "spectral radius 0.5": {"spectral_radius": 0.5},
                "TrapezoidalIndex2 (undamped)": {"solver": "TrapezoidalIndex2"}}
    rows = []
    for name, opts in variants.items():
        runs = [run_exudyn(scene, h, opts) for _ in range(repeats)]
        rows.append({"setting": name, "h": h, "cpu_s": min(r["cpu_s"] for r in runs),
                     "error_m": max_distance(runs[0]["tip"], ref), "newton": runs[0]["newton"],
                     "jacobians": runs[0]["jacobians"]})
    return rows


def main(argv=None) -> dict:
    """Run the study, print the tables, write the JSON and the figure; return the results."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="3 settings per code, 1 round, h_ref 1e-4; "
                   "writes nothing unless --json / --figure are given")
    p.add_argument("--repeats", type=int, default=None, help="rounds (default 3, quick 1)")
    p.add_argument("--json", default=None, help=f"default {JSON_OUT.relative_to(ROOT)}")
    p.add_argument("--figure", default=None, help=f"default {FIGURE_OUT.relative_to(ROOT)}")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.exudyn_peer", argv), extra=("exudyn",))
    scenes = {"cable": load_scene(CABLE_SCENE), "shear": load_scene(None)}
    rtols, steps = ((1e-2, 1e-3, 1e-5), (5e-3, 1e-3, 2e-4)) if args.quick else (RTOLS, STEPS)
    bdf2_rtols = (1e-3, 3e-4) if args.quick else BDF2_RTOLS
    repeats = args.repeats or (1 if args.quick else 3)
    info = {"strain_measures": exudyn_strain_measures()}
    for element in scenes:  # warm-up: compiled code from the disk cache, libraries loaded
        for compiled in (False, True):
            warm = with_tolerance(scenes[element], 1e-3)
            simulate(warm, SolverOptions.of(warm, method="index1", compiled=compiled),
                     progress=False)
    run_exudyn(scenes["cable"], 1e-2)
    refs = references(scenes, args.quick)
    series = {k: best_of(v) for k, v in _rounds(scenes, rtols, steps, bdf2_rtols, repeats).items()}
    for label, rows in series.items():
        ref = refs["exudyn" if label.startswith("Exudyn") else label.split()[1].rstrip(",")]["tip"]
        for r in rows:
            r["error_m"] = max_distance(r.pop("tip"), ref)
    info.update(_summary(series, refs, scenes, args.quick))
    info["options_probe"] = options_probe(scenes["cable"], refs["exudyn"]["tip"], repeats=repeats)
    info["references"] = {k: {q: v for q, v in r.items() if q != "tip"} for k, r in refs.items()}
    info["series"] = series
    info["settings"] = {"exudyn": {"solver": "GeneralizedAlpha", "spectral_radius": SPECTRAL_RADIUS,
                                   "newton": "modified (default)", "linear_solver": "EigenSparse",
                                   "constraints": "index 3 (CoordinateConstraint)"},
                        "ours": {"form": "index1", "integrator": "IDAS", "atol": "rtol/100"},
                        "repeats": repeats}
    _print(info)
    path = provenance.output(args.json, JSON_OUT, args.quick)
    if path:
        provenance.write_json(path, info, prov)
    figure = provenance.output(args.figure, FIGURE_OUT, args.quick)
    if figure:
        _plot(series, figure)
    return info


def _rounds(scenes, rtols, steps, bdf2_rtols, repeats) -> dict[str, list[list[dict]]]:
    rounds = [one_round(scenes, rtols, steps, bdf2_rtols) for _ in range(repeats)]
    return {label: [r[label] for r in rounds] for label in rounds[0]}


def _summary(series: dict, refs: dict, scenes: dict, quick: bool) -> dict:
    """Model difference, CPU at 1 mm (Exudyn / ours), shear against cable at TARGETS."""
    d = np.hypot(*(refs["exudyn"]["tip"] - refs["cable"]["tip"]).T)
    ours_in_exudyn = run_exudyn(scenes["cable"], 1e-3 if quick else 2e-4, user_strains=True)
    out = {"model_difference": {
        "max_m": float(d.max()), "at_t_s": float(OUT_TIMES[d.argmax()]),
        "tip_at_1s_exudyn_m": refs["exudyn"]["tip"][-1].tolist(),
        "tip_at_1s_ours_m": refs["cable"]["tip"][-1].tolist(),
        "exudyn_with_our_strains_vs_ours_m": max_distance(ours_in_exudyn["tip"], refs["cable"]["tip"]),
        "exudyn_with_our_strains_step_s": 1e-3 if quick else 2e-4}}
    for rows in series.values():
        for r in rows:
            r["total_cpu_s"] = r["cpu_s"] + r["setup_cpu_s"]
    at = {label: {f"{t:g}": cpu_at_error(rows, t) for t in LEVELS} for label, rows in series.items()}
    out["at_error"] = at
    # the measured runs themselves: the cheapest run of each series whose error is <= 1 mm
    out["cheapest_run_within_1mm"] = {
        label: min(({"setting": r["setting"], "cpu_s": r["cpu_s"], "error_m": r["error_m"]}
                    for r in rows if r["error_m"] <= 1e-3), key=lambda r: r["cpu_s"], default=None)
        for label, rows in series.items()}
    ours = [label for label in series if label.startswith("ours cable")]
    out["peer"] = {label: {f"{t:g} m": _ratio(at["Exudyn gen.-alpha"][f"{t:g}"], at[label][f"{t:g}"])
                           for t in LEVELS} for label in ours}
    for label in ours:  # building the model (ours) and the mbs with Assemble (Exudyn) added
        out["peer"][label]["1 mm, with set-up"] = _ratio(
            *(cpu_at_error(series[k], 1e-3, "total_cpu_s") for k in ("Exudyn gen.-alpha", label)))
        # IDAS stepping only: the simulate call less integrator set-up and output evaluation
        out["peer"][label]["1 mm, IDAS stepping only"] = _ratio(
            cpu_at_error(series["Exudyn gen.-alpha"], 1e-3),
            cpu_at_error([dict(r, cpu_s=r["idas_cpu_s"]) for r in series[label]], 1e-3))
    out["shear_vs_cable"] = {
        f"{kind}, {t:g} m": _ratio(at[f"ours shear, {kind}"][f"{t:g}"], at[f"ours cable, {kind}"][f"{t:g}"],
                                   ("shear", "cable"))
        for kind in ("interpreted", "compiled") for t in TARGETS}
    return out


def _ratio(a: dict, b: dict, names=("Exudyn", "ours")) -> dict:
    """Which of two CPU estimates is less, and slower / faster."""
    if not (a["cpu_s"] and b["cpu_s"]):
        return {"faster": None, "ratio": None}
    return {"faster": names[0] if a["cpu_s"] < b["cpu_s"] else names[1],
            "ratio": max(a["cpu_s"], b["cpu_s"]) / min(a["cpu_s"], b["cpu_s"]),
            names[0] + "_cpu_s": a["cpu_s"], names[1] + "_cpu_s": b["cpu_s"]}


def _print(info: dict) -> None:
    print("| code | setting | CPU s (min) | CPU s (rounds) | error (m) | set-up CPU s | steps |")
    print("|---|---|---|---|---|---|---|")
    for label, rows in info["series"].items():
        for r in rows:
            rounds = " / ".join(f"{c:.3f}" for c in r["cpu_rounds_s"])
            print(f"| {label} | {r['setting']} | {r['cpu_s']:.3f} | {rounds} | {r['error_m']:.2e} | "
                  f"{r['setup_cpu_s']:.3f} | {r['steps']} |")
    for key in ("model_difference", "peer", "cheapest_run_within_1mm", "shear_vs_cable",
                "strain_measures", "references"):
        print(f"\n{key}:\n{json.dumps(info[key], indent=1, default=float)}")
    print("\nCPU s at tip error (Pareto front, log-log):")
    for label, v in info["at_error"].items():
        print(f"  {label:28s} " + "  ".join(f"{t} m: {x['cpu_s'] or float('nan'):.3f} ({x['bound']})"
                                            for t, x in v.items()))
    print("\nExudyn options at h = 1e-3 s:")
    for r in info["options_probe"]:
        print(f"  {r['setting']:30s} CPU {r['cpu_s']:.3f} s  error {r['error_m']:.2e} m  "
              f"Newton {r['newton']}  Jacobians {r['jacobians']}")


def _plot(series: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    panels = (("Exudyn ObjectANCFCable2D vs our cable (12 elements)", ("Exudyn", "ours cable")),
              ("Ours: shear (default scene) vs cable element", ("ours cable", "ours shear")))
    colours = dict(zip(series, ("k", "tab:orange", "tab:red", "tab:cyan", "tab:blue", "tab:olive",
                                "tab:green", "tab:purple")))
    for ax, (title, prefixes) in zip(axes, panels):
        for label, rows in series.items():
            if label.startswith(prefixes) and not (ax is axes[1] and "BDF-2" in label):
                unit = " (h in s)" if "Exudyn" in label else " (rtol)"
                ax.loglog([r["error_m"] for r in rows], [r["cpu_s"] for r in rows], "o-",
                          color=colours[label], label=label + unit)
                for r in rows:
                    ax.annotate(r["setting"].split("=")[1], (r["error_m"], r["cpu_s"]), fontsize=6,
                                color=colours[label], xytext=(3, 3), textcoords="offset points")
        for t in TARGETS:
            ax.axvline(t, color="grey", lw=0.8, ls="--")
        ax.set(xlabel="max tip error over t in [0, 1] s, vs own reference (m)", title=title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("CPU time (s, process_time, min over rounds)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
