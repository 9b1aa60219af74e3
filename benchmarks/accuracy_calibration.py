"""Calibration of ``solver.accuracy``: on every shipped scene and accuracy, the error the mapping
reaches and its CPU against the cheapest setting the scan finds for that error.

For each scene of ``SCENES``: the scan of :mod:`benchmarks.accuracy_scan` (read from
``benchmarks/data/accuracy_scan/NAME.json``, run and written there when missing), then the scene
with its own ``rtol``, ``atol``, ``atol_v`` and ``max_order`` removed and ``solver.accuracy`` set
to each of ``ACCURACIES``: the error of that run (largest node distance from the scan's
reference, the same converged run) must be at most the accuracy, and its CPU is divided by the
least CPU of any scanned setting whose error is at most the accuracy (1.0: the mapping found the
cheapest; the scan's own timings are the least of two runs, as here).

    python -m benchmarks.accuracy_calibration [--scenes NAME ...] [--json F]
    python -m benchmarks.accuracy_calibration --fit       # the mapping's family, fitted on scans
    python -m benchmarks.accuracy_calibration --scaling   # default accuracy, 6..96 elements
    python -m benchmarks.accuracy_calibration --markdown  # the table of the stored data
    python -m benchmarks.accuracy_calibration --update --scenes NAME ...  # rerun some scenes

``--fit`` searches the family the mapping belongs to (order switch, rtol per accuracy and order,
atol and atol_v ratios) on the stored scans alone and prints the members that reach every
accuracy on every scan, most cases within 1.5x of the cheapest first, and the shipped member:
the evidence for the constants of ``ancf_core/engine/accuracy.py``.
``--scaling``: CPU per simulated second of the pendulum at the default accuracy, 6 to 96 elements.
Writes ``benchmarks/data/accuracy_calibration.json`` (``accuracy_scaling.json``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from pathlib import Path

from ancf_core.engine.accuracy import CHOSEN_KEYS, DEFAULT_ACCURACY, fastest_frequency
from ancf_core.engine.options import SolverOptions
from ancf_core.scene import load_scene, load_scene_mapping, parse_scene

from benchmarks import accuracy_scan, provenance

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data"
SCANS = DATA / "accuracy_scan"

STIFF = {"orders": (2,), "repeats": 1, "vel_ratios": (10.0, 100.0),
         "accuracies": (1e-2, 1e-3, 1e-4, 1e-5)}
"""Scan options of the stiff, undamped scenes (steel, slender): BDF-5 takes ~10^6 steps there at
every rtol (its step is held by modes of 10^5-10^6 rad/s) and order 2 with the velocities at
atol takes minutes per run, so the scan is order 2 with loose velocities; 1e-6 m, where the
mapping chooses BDF-5, is not run (hours)."""

SCENES = {
    "pendulum": (None, {}),
    "pendulum_6el": ("examples/scenes/pendulum_6el.toml", {}),
    "pendulum_96el": ("examples/scenes/pendulum_96el.toml", {"orders": (2, 5), "repeats": 1}),
    "pendulum_cable": ("examples/scenes/pendulum_cable.toml", {}),
    "pendulum_g50": ("examples/scenes/pendulum_g50.toml", {}),
    "pendulum_printed_inertia": ("examples/scenes/pendulum_printed_inertia.toml", {}),
    "pendulum_slender": ("examples/scenes/pendulum_slender.toml",
                         {**STIFF, "reference_rtol": 1e-9}),
    "pendulum_steel": ("examples/scenes/pendulum_steel.toml",
                       {**STIFF, "reference_rtol": 1e-8}),
    "cantilever_tip_force": ("examples/scenes/cantilever_tip_force.toml",
                             {"orders": (2, 5), "repeats": 1, "reference_rtol": 1e-8}),
    "cantilever_tip_moment": ("examples/scenes/cantilever_tip_moment.toml",
                              {"orders": (2, 5), "repeats": 1, "reference_rtol": 1e-8}),
    "slider_crank": ("examples/scenes/slider_crank.toml",
                     {"orders": (2,), "reference_rtol": 1e-9}),
}
"""Name: (scene file, scan options). The steel scenes stall at a reference rtol of 1e-10 (their
residual's round-off exceeds it) and take 1e-8, far below the 1e-6 m asked for at most. The
slider-crank's and the stiff scenes' scans leave BDF-5 out: it took 0.8-1.1 million steps
(36-55 s) on the slider-crank at every rtol of an unfinished scan, against 0.2-0.9 s at order 2
(docs/performance.md, "Accuracy")."""

ACCURACIES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
"""The accuracies (m) calibrated; the default (:data:`DEFAULT_ACCURACY`) is added to them."""
CPU_RATIO_GOAL = 1.5
"""The mapping's CPU at most this times the scan's cheapest for the same error."""


def pendulum_mesh(elements: int, *overrides: str):
    """The default pendulum on ``elements`` elements, without the r_y outputs, with further
    ``overrides`` ("key=value"): the scene of the mesh studies."""
    return load_scene(None, overrides=[f"beam.elements={elements}", "outputs.ry_norm_at=[]",
                                       *overrides])


def scene_at(path, accuracy: float):
    """The scene of ``path`` (None: the default) with ``solver.accuracy`` = ``accuracy`` (m) and
    none of its own tolerance keys, so that the mapping chooses all of them."""
    mapping = load_scene_mapping(path)
    solver = {k: v for k, v in mapping.get("solver", {}).items() if k not in CHOSEN_KEYS}
    mapping["solver"] = {**solver, "accuracy": accuracy}
    return parse_scene(mapping, Path(path).stem if path else "pendulum")


def stored_scan(name: str, path, options: dict) -> dict:
    """The scan of scene ``name``: from ``SCANS/name.json``, or run and written there."""
    file = SCANS / f"{name}.json"
    if file.exists():
        return json.loads(file.read_text())
    scene = load_scene(path)
    forms = [scene.solver.method]
    result = accuracy_scan.scan(
        scene, forms, accuracy_scan.grid(forms, options.get("orders", accuracy_scan.ORDERS),
                                         options.get("vel_ratios", accuracy_scan.VEL_RATIOS)),
        repeats=options.get("repeats", 2), log=lambda *_: None,
        reference_rtol=options.get("reference_rtol", accuracy_scan.REFERENCE["rtol"]))
    provenance.write_json(file, result, provenance.envelope(
        f"benchmarks.accuracy_scan.scan on {name} (from benchmarks.accuracy_calibration)"))
    return result


def calibrate(name: str, path, options: dict, log=print) -> dict:
    """Scene ``name`` at every accuracy: the mapping's settings, error (m), CPU (s), and the
    scan's cheapest setting for that error."""
    scan = stored_scan(name, path, options)
    rows = []
    runner = None
    for accuracy in sorted({*options.get("accuracies", ACCURACIES), DEFAULT_ACCURACY},
                           reverse=True):
        scene = scene_at(path, accuracy)
        if runner is None:  # one model and one reference for all accuracies
            runner = accuracy_scan.Runner(scene)
            reference, _ = accuracy_scan.reference_run(
                runner, scene.solver.method, scan["reference"]["rtol"])
        setting = {k: getattr(SolverOptions.of(scene), k) for k in CHOSEN_KEYS}
        results, cpu, steps, failure = runner.run(setting, options.get("repeats", 2),
                                                  max_steps=scene.solver.max_steps)
        error = accuracy_scan.position_error(results, reference, scene) if results else math.inf
        best = accuracy_scan.cheapest(scan["rows"], accuracy)
        row = {"scene": name, "accuracy_m": accuracy, **setting, "error_m": error, "cpu_s": cpu,
               "steps": steps, "failure": failure,
               "cheapest": best, "cpu_ratio": cpu / best["cpu_s"] if best else None}
        rows.append(row)
        log(f"{name:26s} {accuracy:.0e} m: order {setting['max_order']} rtol "
            f"{setting['rtol']:.1e} -> error {error:.2e} m ({error / accuracy:.2f} of it), CPU "
            f"{cpu * 1e3:.1f} ms = {row['cpu_ratio'] or math.nan:.2f} x the cheapest")
    return {"scene": name, "reference_check_m": scan["reference_check_m"], "rows": rows}


# --- the family the mapping was chosen from -----------------------------------------------------

def _grid_key(order, rtol, atol, atol_v) -> tuple:
    half = lambda x: round(2 * math.log10(x))  # noqa: E731 - the scan's half-decade grid
    return order, half(rtol), half(atol), None if atol_v == 0 else half(atol_v)


def family(threshold, per_accuracy_2, per_accuracy_5, atol_ratio, velocity_2, velocity_5):
    """One member of the mapping's family: (accuracy (m), length (m), fastest mode (rad/s)) ->
    setting on the scan's grid. Order 2 when accuracy / length x fastest >= ``threshold``
    (rad/s); rtol the
    half decade below ``per_accuracy_<order>`` accuracy / length; ``atol`` = ``atol_ratio``
    rtol; ``atol_v`` = ``velocity_<order>`` atol (None: atol_v = atol)."""
    def mapping(accuracy, length, fastest):
        relative = accuracy / length
        order = 2 if relative * fastest >= threshold else 5
        factor, ratio = ((per_accuracy_2, velocity_2) if order == 2
                         else (per_accuracy_5, velocity_5))
        rtol = 10.0 ** (math.floor(2 * math.log10(factor * relative) + 1e-9) / 2)
        atol = rtol * atol_ratio
        return order, rtol, atol, 0.0 if ratio is None else atol * ratio
    return mapping


SHIPPED = (5.0, 0.001, 0.03, 1.0, 10.0, 10.0)
"""The member of :func:`family` that ``ancf_core/engine/accuracy.py`` implements (for beams >= 1 m)."""


def fit(scans: dict, meshes: dict, accuracies=tuple(sorted({*ACCURACIES, DEFAULT_ACCURACY}))
        ) -> list[dict]:
    """Every member of :func:`family` judged on the stored scans alone (``meshes``: scene ->
    (length m, fastest mode rad/s)): ``{"params", "missed", "unscanned", "good", "mean",
    "worst_cpu", "worst_error"}`` with ``missed`` the (scene, accuracy m, error / accuracy) it
    does not reach, ``unscanned`` the (scene, accuracy m) whose setting the scan does not hold
    (the calibration runs them), ``good`` its cases within both goals and ``mean`` the geometric
    mean of its CPU ratios to the cheapest. Ranked by fewest misses and unscanned together, then
    most cases within both goals, then lowest mean (not the worst ratio: that is one scene's,
    the steel pendulum's erratic cheapest at 500x)."""
    index = {n: {_grid_key(r["max_order"], r["rtol"], r["atol"], r["atol_v"]): r
                 for r in s["rows"]} for n, s in scans.items()}
    best = {(n, a): accuracy_scan.cheapest(s["rows"], a) for n, s in scans.items()
            for a in accuracies}
    out = []
    for params in itertools.product((0.17, 0.5, 1.7, 5.0, 17.0, 50.0, 170.0, 500.0),
                                    (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0),
                                    (0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0), (1.0, 1e-2),
                                    (None, 10.0, 100.0), (None, 10.0, 100.0)):
        mapping = family(*params)
        missed, unscanned, good, logs, worst_cpu, worst_error = [], [], 0, [], 0.0, 0.0
        for n in scans:
            for accuracy in accuracies:
                cheapest = best[(n, accuracy)]
                if cheapest is None:
                    continue  # no scanned setting reaches it: below what the reference checks
                row = index[n].get(_grid_key(*mapping(accuracy, *meshes[n])))
                if row is None or row["error_m"] is None:
                    unscanned.append((n, accuracy))
                    continue
                error, cpu = row["error_m"] / accuracy, row["cpu_s"] / cheapest["cpu_s"]
                if error > 1:
                    missed.append((n, accuracy, round(error, 2)))
                worst_error, worst_cpu = max(worst_error, error), max(worst_cpu, cpu)
                good += error <= 1 and cpu <= CPU_RATIO_GOAL
                logs.append(math.log(cpu))
        out.append({"params": params, "missed": missed, "unscanned": unscanned, "good": good,
                    "mean": math.exp(sum(logs) / len(logs)) if logs else math.inf,
                    "worst_cpu": worst_cpu, "worst_error": worst_error})
    # a setting the scan does not hold counts as a miss: not shown to reach its accuracy
    return sorted(out, key=lambda c: (len(c["missed"]) + len(c["unscanned"]), -c["good"],
                                      c["mean"]))


# --- cost against mesh at the default accuracy --------------------------------------------------

def scaling(elements=(6, 12, 24, 48, 96), t_end: float = 1.0, accuracy=DEFAULT_ACCURACY,
            log=print) -> list[dict]:
    """CPU per simulated second (s/s) and steps of the pendulum at ``accuracy`` (m), compiled."""
    rows = []
    for n in elements:
        scene = pendulum_mesh(n, f"solver.t_end={t_end}", f"solver.accuracy={accuracy}")
        runner = accuracy_scan.Runner(scene)
        setting = {k: getattr(SolverOptions.of(scene), k) for k in CHOSEN_KEYS}
        _, cpu, steps, failure = runner.run(setting, repeats=2, max_steps=scene.solver.max_steps)
        rows.append({"elements": n, **setting, "cpu_per_sim_s": cpu / t_end, "steps": steps,
                     "failure": failure})
        log(f"{n:3d} elements: {cpu / t_end:.3f} s per simulated s, {steps} steps")
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", nargs="*", default=list(SCENES))
    p.add_argument("--fit", action="store_true")
    p.add_argument("--scaling", action="store_true")
    p.add_argument("--markdown", action="store_true", help="the table of the stored data")
    p.add_argument("--update", action="store_true",
                   help="rerun only --scenes and keep the file's other scenes (each scene keeps "
                        "the provenance of its own run)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    if args.fit:
        scans = {n: json.loads((SCANS / f"{n}.json").read_text()) for n in args.scenes
                 if (SCANS / f"{n}.json").exists()}
        loaded = {n: load_scene(SCENES[n][0]) for n in scans}
        # the family's atol = ratio x rtol is the mapping's only on beams of 1 m or more
        meshes = {n: (s.beam.length, fastest_frequency(s.beam, s.material))
                  for n, s in loaded.items() if s.beam.length >= 1.0}
        scans = {n: scans[n] for n in meshes}
        ranked = fit(scans, meshes)
        cases = sum(accuracy_scan.cheapest(s["rows"], a) is not None for s in scans.values()
                    for a in {*ACCURACIES, DEFAULT_ACCURACY})
        print(f"scans: {', '.join(scans)} ({cases} cases)")
        shipped = next(c for c in ranked if c["params"] == SHIPPED)
        for c in [*ranked[:8], shipped]:
            print(f"{'shipped: ' if c['params'] == SHIPPED else ''}{c['good']} of {cases} within "
                  f"both goals, missed {c['missed']}, unscanned {c['unscanned']}, CPU ratio "
                  f"geometric mean {c['mean']:.2f}, worst {c['worst_cpu']:.2f}: (threshold, "
                  f"rtol per accuracy at 2, at 5, atol ratio, atol_v ratios at 2, at 5) = "
                  f"{c['params']}")
        return ranked
    prov = provenance.envelope(provenance.command("benchmarks.accuracy_calibration", argv))
    if args.scaling:
        rows = scaling()
        provenance.write_json(args.json or DATA / "accuracy_scaling.json",
                              {"accuracy_m": DEFAULT_ACCURACY, "rows": rows}, prov)
        return rows
    if args.markdown:
        stored = json.loads(Path(args.json or DATA / "accuracy_calibration.json").read_text())
        print(markdown(stored["scenes"]))
        return stored
    file = Path(args.json or DATA / "accuracy_calibration.json")
    results = []
    for n in args.scenes:
        results.append({**calibrate(n, *SCENES[n]), "provenance": prov})
    if args.update and file.exists():  # the other scenes as stored, each with its provenance
        stored = json.loads(file.read_text())
        kept = {s["scene"]: {"provenance": stored["provenance"], **s} for s in stored["scenes"]}
        kept.update({r["scene"]: r for r in results})
        results = [kept[n] for n in SCENES if n in kept]
    provenance.write_json(file, {"scenes": results}, prov)
    print(markdown(results))
    return results


def markdown(results: list[dict]) -> str:
    """The calibration as a Markdown table: per scene, the error reached (as a fraction of the
    accuracy) and the CPU (as a multiple of the scan's cheapest) at each accuracy."""
    accuracies = sorted({r["accuracy_m"] for s in results for r in s["rows"]}, reverse=True)
    head = "| scene (reference check, m) | " + " | ".join(f"{a:.0e} m" for a in accuracies) + " |"
    lines = [head, "|---|" + "---|" * len(accuracies)]
    for s in results:
        cells = []
        for a in accuracies:
            r = next((r for r in s["rows"] if r["accuracy_m"] == a), None)
            if r is None or not math.isfinite(r["error_m"]):
                cells.append("failed" if r else "-")
                continue
            ratio = "no scanned setting reaches it" if r["cpu_ratio"] is None \
                else f"{r['cpu_ratio']:.2f}x"
            mark = "" if r["error_m"] <= a else " **over**"
            cells.append(f"o{r['max_order']} {r['rtol']:.0e}: {r['error_m'] / a:.2g}{mark}, "
                         f"{ratio}")
        lines.append(f"| {s['scene']} ({s['reference_check_m']:.0e}) | " + " | ".join(cells) + " |")
    checked = [r for s in results for r in s["rows"] if r["cpu_ratio"] is not None]
    within = sum(r["error_m"] <= r["accuracy_m"] for r in checked)
    cheap = sum(r["error_m"] <= r["accuracy_m"] and r["cpu_ratio"] <= CPU_RATIO_GOAL
                for r in checked)
    lines.append(f"\nOf the {len(checked)} cases some scanned setting reaches: error within the "
                 f"accuracy in {within}, and CPU within {CPU_RATIO_GOAL:g}x the cheapest as well "
                 f"in {cheap}.")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
