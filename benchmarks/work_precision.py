"""Work-precision study: CPU seconds of the whole integration against the tip-position error.

For the default pendulum (12 shear elements, t in [0, 1] s) and every solver path: IDA (the project's engine) on the
index-1 and GGL DAEs, the eliminated-constraint ODE (CVODE), each with and without compiled
model code, and scipy's Radau/BDF on the eliminated ODE with the CasADi Jacobian. The error is
the largest tip-position distance (m) over the output times from a converged reference of the
same model (index-1, rtol 5e-11, checked against rtol 1e-10; at rtol 1e-11 the start-up failed).
A last IDA path limits the BDF order to 2 with a loose velocity tolerance (``BDF2_SOLVER``), for
errors of 1e-4 m and more. CPU is the solve call on a model built beforehand (the model build is
recorded apart), the least of ``--repeats`` interleaved rounds. Writes the rows
(``benchmarks/data/work_precision_<scene>.json``) and a PNG (``docs/figures``).

    python -m benchmarks.work_precision [--scene S.toml] [--quick] [--json FILE] [--out DIR]
    python -m benchmarks.work_precision --markdown     # the docs' tables of the stored JSON
    python -m benchmarks.work_precision --summarise    # summary and plot of the stored JSON

``--quick``: rtol 1e-4 and 1e-6, no scipy, one round; writes only where ``--json`` / ``--out``
say.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.integrate import IntegrationError
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance, references
from benchmarks.pareto import cpu_at_error

HERE = Path(__file__).resolve().parent
# BDF order <= 2 (A-stable) and velocities held to 1e-3 m/s absolute: IDA steps over the
# undamped fast vibrations instead of resolving them (docs/performance.md, loose tolerances).
BDF2_SOLVER = {"max_order": 2, "atol_v": 1e-3}
# BDF order <= 5 with velocities to 1e-2 m/s absolute (the tip moves at up to 8 m/s): measured
# on 2026-12-17 the cheapest run within 1e-4 m (rtol 1e-4, 8.5e-5 m, 1973 steps against 2614).
LOOSE_V_SOLVER = {"atol_v": 1e-2}
PATHS = [  # (label, form, compiled, solver overrides)
    ("IDA index-1", "index1", False, {}), ("IDA index-1, compiled", "index1", True, {}),
    ("IDA GGL", "ggl", False, {}), ("IDA GGL, compiled", "ggl", True, {}),
    ("CVODE eliminated", "eliminate", False, {}),
    ("CVODE eliminated, compiled", "eliminate", True, {}),
    ("IDA index-1, compiled, BDF-2, atol_v 1e-3", "index1", True, BDF2_SOLVER),
    ("IDA index-1, compiled, atol_v 1e-2", "index1", True, LOOSE_V_SOLVER),
]
# rtol; 1e-2 added: Radau's error is ~1e-6 m at 1e-3; 1e-1 added on 2026-12-17: at 1e-2 it is
# already 4.8e-5 m, so Radau's cost at 1e-4 m was only bounded, not measured
SCIPY_TOLS = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5]
# scipy BDF at rtol 1e-1 ended 1 m off (2026-12-17 21:05), then failed at t = 0.87 s after
# 4.5-5.6 min per run (23:17): half of the study's time for a row on no Pareto front
SCIPY_BDF_TOLS = SCIPY_TOLS[1:]


def with_tolerance(scene, rtol: float, atol_ratio: float = 1e-2, **solver):
    """The scene with rtol and atol = atol_ratio * rtol (m, m/s), and other ``solver`` keys."""
    return replace(scene, solver=replace(scene.solver, rtol=rtol, atol=rtol * atol_ratio, **solver))


def tip(results) -> np.ndarray:
    """(N, 2) tip positions (m)."""
    return np.column_stack([results["tip_x"], results["tip_y"]])


def run(scene, label, form, compiled, rtol, ref, solver=None):
    """(label, rtol, CPU s, error m, steps) of one run; scipy labels use tests.integration.scipy_baseline.

    CPU is the solve call on a model built beforehand (``build_cpu_s``, the same for every path
    of one scene): ``simulate`` (integrator construction, integration, outputs) and scipy's
    ``simulate_scipy`` (its ODE Functions, ``solve_ivp``, outputs).
    """
    s = with_tolerance(scene, rtol, **(solver or {}))
    t0 = time.process_time()
    model = build_model(s)
    t1 = time.process_time()
    try:
        if label.startswith("scipy"):
            from tests.integration.scipy_baseline import simulate_scipy

            r = simulate_scipy(s, method=form, compiled=compiled, model=model)
        else:
            r = simulate(s, SolverOptions.of(s, method=form, compiled=compiled), model=model)
    except IntegrationError as err:  # kept as a row, with no error: on no Pareto front
        return {"path": label, "rtol": rtol, "cpu_s": time.process_time() - t1,
                "build_cpu_s": t1 - t0, "error_m": None, "steps": 0,
                "failed": str(err), "t_reached_s": err.t_reached}
    cpu = time.process_time() - t1
    err = float(np.hypot(*(tip(r) - ref).T).max())
    return {"path": label, "rtol": rtol, "cpu_s": cpu, "build_cpu_s": t1 - t0, "error_m": err,
            "steps": int(r.stats.get("nsteps", r.stats.get("nfev", 0)))}


LEVELS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)  # m, tip errors at which the paths are compared


def summarise(rows: list[dict]) -> dict:
    """CPU (s) of every path at each error level (log-log on its Pareto front, as the Exudyn
    study), the fastest IDA/CVODE path there, and each scipy path's CPU over it."""
    paths = {}
    for r in rows:
        paths.setdefault(r["path"], []).append(dict(r, setting=f"rtol={r['rtol']:g}"))
    at = {label: {f"{t:g}": cpu_at_error(rs, t) for t in LEVELS} for label, rs in paths.items()}
    out = {"at_error": at, "scipy_over_fastest": {}}
    for t in map(lambda t: f"{t:g}", LEVELS):
        ours = {k: v[t] for k, v in at.items() if not k.startswith("scipy") and v[t]["cpu_s"]}
        if not ours:
            continue
        best = min(ours, key=lambda k: ours[k]["cpu_s"])
        for label in (k for k in at if k.startswith("scipy")):
            if at[label][t]["cpu_s"]:
                out["scipy_over_fastest"].setdefault(label, {})[f"{t} m"] = {
                    "ratio": at[label][t]["cpu_s"] / ours[best]["cpu_s"], "fastest": best,
                    "fastest_cpu_s": ours[best]["cpu_s"], "fastest_bound": ours[best]["bound"],
                    "scipy_cpu_s": at[label][t]["cpu_s"], "scipy_bound": at[label][t]["bound"]}
    return out


def markdown(info: dict) -> str:
    """The docs' tables (docs/performance.md, "Work-precision") from the stored JSON."""
    rows = info["rows"]
    paths = list(dict.fromkeys(r["path"] for r in rows))
    tols = sorted({r["rtol"] for r in rows}, reverse=True)
    lines = ["| path | " + " | ".join(f"rtol {t:.0e}" for t in tols) + " |",
             "|---|" + "---|" * len(tols)]
    for path in paths:
        cells = {r["rtol"]: r for r in rows if r["path"] == path}
        lines.append(f"| {path} | " + " | ".join(
            f"{cells[t]['cpu_s']:.3f} / {cells[t]['error_m']:.1e}"
            if t in cells and cells[t].get("error_m") else "" for t in tols) + " |")
    lines += ["", "| tip error | fastest path (CPU s) | Radau | ratio | Radau, compiled | ratio |",
              "|---|---|---:|---:|---:|---:|"]
    over = info["summary"]["scipy_over_fastest"]
    for error, r in over["scipy Radau"].items():
        c = over["scipy Radau, compiled"].get(error, {})
        lines.append(f"| {error} | {r['fastest']} ({r['fastest_cpu_s']:.3f}, {r['fastest_bound']}) "
                     f"| {r['scipy_cpu_s']:.2f} | {r['ratio']:.1f}x "
                     f"| {c.get('scipy_cpu_s', float('nan')):.2f} | {c.get('ratio', float('nan')):.1f}x |")
    return "\n".join(lines)


def main(argv=None) -> list[dict]:
    """Run the study; print and write the table (Markdown) and the plot."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default=None)
    p.add_argument("--quick", action="store_true",
                   help="fewer tolerances, no scipy, one round; writes only with --json / --out")
    p.add_argument("--json", default=None, help="default benchmarks/data/work_precision_<scene>.json")
    p.add_argument("--out", default=None, help="folder of the figure (default docs/figures)")
    p.add_argument("--repeats", type=int, default=None,
                   help="rounds; the least CPU is kept (default 3, quick 1)")
    p.add_argument("--summarise", action="store_true",
                   help="only recompute the summary and the plot of the stored JSON (no runs)")
    p.add_argument("--markdown", action="store_true",
                   help="only print the docs' tables from the stored JSON (no runs)")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.work_precision", argv))
    scene = load_scene(args.scene)
    stored = Path(args.json or provenance.DATA / f"work_precision_{scene.name}.json")
    figures = Path(args.out or HERE.parent / "docs" / "figures")
    if args.markdown:
        print(markdown(json.loads(stored.read_text())))
        return []
    if args.summarise:  # the run's provenance stays: the summary is recomputed from its rows
        info = json.loads(stored.read_text())
        info["summary"] = summarise(info["rows"])
        stored.write_text(json.dumps(info, indent=2))
        _plot(info["rows"], figures / f"work_precision_{scene.name}.png")
        print(json.dumps(info["summary"]["scipy_over_fastest"], indent=1))
        return info["rows"]
    repeats = args.repeats or (1 if args.quick else 3)
    ref = references.pendulum_tip(scene)
    tols = [1e-4, 1e-6] if args.quick else [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8]
    paths = PATHS + ([] if args.quick else [("scipy Radau", "Radau", False, {}),
                                            ("scipy Radau, compiled", "Radau", True, {}),
                                            ("scipy BDF", "BDF", False, {}),
                                            ("scipy BDF, compiled", "BDF", True, {})])
    for label, form, compiled, solver in paths:  # warm-up: compile (cached), load the code once
        run(scene, label, form, compiled, 1e-2 if label.startswith("scipy") else 1e-3, ref, solver)
    settings = [(path, rtol) for path in paths
                for rtol in (tols if not path[0].startswith("scipy") else
                             SCIPY_BDF_TOLS if path[1] == "BDF" else SCIPY_TOLS)]
    rounds = [[run(scene, *path[:3], rtol, ref, path[3]) for path, rtol in settings]
              for _ in range(repeats)]  # interleaved: load changes hit every path alike
    rows = []
    for runs in zip(*rounds):
        rows.append(dict(min(runs, key=lambda r: r["cpu_s"]), cpu_rounds_s=[r["cpu_s"] for r in runs]))
        print(f"{rows[-1]['path']:44s} rtol {rows[-1]['rtol']:7.0e}  CPU {rows[-1]['cpu_s']:8.3f} s  "
              f"error {rows[-1]['error_m'] or float('nan'):.2e} m  steps {rows[-1]['steps']}"
              + (f"  FAILED at t = {rows[-1]['t_reached_s']:g} s" if "failed" in rows[-1] else ""),
              flush=True)
    path = provenance.output(args.json, stored, args.quick)
    if path:
        provenance.write_json(path, {"repeats": repeats, "rows": rows, "summary": summarise(rows)},
                              prov, indent=2)
    figures = provenance.output(args.out, figures, args.quick)
    if figures:
        figures.mkdir(parents=True, exist_ok=True)
        _plot(rows, figures / f"work_precision_{scene.name}.png")
    return rows


def _plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 5.5))
    colours = plt.get_cmap("tab20").colors  # 11 paths: tab10 would repeat a colour
    for k, label in enumerate(dict.fromkeys(r["path"] for r in rows)):
        rs = [r for r in rows if r["path"] == label and r["error_m"] is not None]
        style = "s--" if label.startswith("scipy") else "o-"  # the baselines dashed
        ax.loglog([r["error_m"] for r in rs], [r["cpu_s"] for r in rs], style, label=label,
                  color=colours[(2 * k) % 20 if k < 10 else 2 * (k - 10) + 1])
    ax.set(xlabel="max tip-position error over [0, 1] s (m)",
           ylabel="CPU time of the solve call (s, model prebuilt)",
           title="Work-precision, default pendulum (12 shear elements)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # off the curves
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
