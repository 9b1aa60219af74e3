"""Calibration of the integrator ``solver.accuracy`` chooses: adaptive Bathe's error law on every
shipped scene, and the mapping's choice against the other integrator at each accuracy.

Per scene (those of :data:`benchmarks.accuracy_calibration.SCENES` and the cable pendulum on
``CABLE_MESHES`` elements), against the converged IDA run of :mod:`benchmarks.accuracy_scan`
(largest node distance over the output times, m):

* ``scan``: adaptive Bathe (``solver.integrator = "bathe"``, no step) at rtol 1e-3 ... 1e-9 in
  half decades (atol = rtol min(1, L), the velocities at atol): error, CPU, steps; and per
  accuracy the largest rtol whose run and every tighter one meet it, with the factor
  K = accuracy / (L rtol^(2/3)) it needed (``ancf_core.engine.accuracy.BATHE_ERROR_FACTOR`` is
  the largest K of the scenes Bathe is chosen on);
* ``choice``: the scene with only ``solver.accuracy`` set (its own tolerance keys removed) at each
  of ``ACCURACIES``: the integrator the mapping picks, its error and CPU, and the same accuracy
  with the other integrator forced (``solver.integrator`` = "ida" or "bathe"), so that the table
  shows whether the choice was the cheaper one that meets the accuracy.

CPU: ``stats["cpu_time"]`` of the compiled run (model built before), least of 2.

    python -m benchmarks.onestep_accuracy [--scenes NAME ...] [--json F]   # ~25 min
    python -m benchmarks.onestep_accuracy --markdown     # the tables of the stored data
    python -m benchmarks.onestep_accuracy --scenes NAME ... --merge  # rerun some scenes

``--markdown`` also prints the work-precision fronts of both integrators on the 12- and
96-element default pendulums (:func:`fronts`).

Writes ``benchmarks/data/onestep_accuracy.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ancf_core.engine.accuracy import integrator_for
from ancf_core.engine.options import SolverOptions
from ancf_core.scene import load_scene

from benchmarks import accuracy_calibration, accuracy_scan, provenance

ROOT = Path(__file__).resolve().parents[1]
JSON_OUT = ROOT / "benchmarks" / "data" / "onestep_accuracy.json"
CABLE = "examples/scenes/pendulum_cable.toml"
CABLE_MESHES = (6, 24, 96)
ROOT_TORQUE = "examples/scenes/pendulum_root_torque.toml"
RTOLS = [10.0 ** (-k / 2) for k in range(6, 19)]  # 1e-3 .. 1e-9
ACCURACIES = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
MAX_STEPS = 100_000  # per output interval: a crawling setting fails, it is never the cheapest


def scenes(names=None) -> dict:
    """Name: (path, overrides, reference rtol) of the scenes studied."""
    out = {name: (path, [], opts.get("reference_rtol", accuracy_scan.REFERENCE["rtol"]))
           for name, (path, opts) in accuracy_calibration.SCENES.items()}
    for n in CABLE_MESHES:
        out[f"cable_{n}el"] = (CABLE, [f"beam.elements={n}"], accuracy_scan.REFERENCE["rtol"])
    # 3 s, and FMU inputs (Bathe's for that reason); the torque 0 N m in a direct run
    out["pendulum_root_torque"] = (ROOT_TORQUE, [], accuracy_scan.REFERENCE["rtol"])
    return {k: v for k, v in out.items() if names is None or k in names}


def bathe(rtol: float, length: float) -> dict:
    """Adaptive Bathe at ``rtol`` (the scan's setting)."""
    atol = rtol * min(1.0, length)
    return {"integrator": "bathe", "rtol": rtol, "atol": atol, "atol_v": atol}


def largest_rtol(rows: list[dict], accuracy: float) -> dict | None:
    """The row of the largest rtol whose error, and that of every tighter rtol, is within
    ``accuracy`` (m); None when none is."""
    rows = sorted(rows, key=lambda r: -r["rtol"])
    for i, row in enumerate(rows):
        if all(r["error_m"] is not None and r["error_m"] <= accuracy for r in rows[i:]):
            return row
    return None


def _timed(runner, setting: dict, reference, scene) -> dict:
    results, cpu, steps, failure = runner.run(setting, 2, max_steps=MAX_STEPS)
    error = accuracy_scan.position_error(results, reference, scene) if results else math.inf
    return {"error_m": None if math.isinf(error) else error,
            "cpu_s": None if math.isinf(cpu) else cpu, "steps": steps, "failure": failure}


def study(name: str, path, overrides, reference_rtol: float, log=print) -> dict:
    """Scene ``name``: the Bathe scan, the K each accuracy needed, the mapping's choices."""
    scene = load_scene(path, overrides=overrides)
    runner = accuracy_scan.Runner(scene)
    reference, check_m = accuracy_scan.reference_run(runner, scene.solver.method, reference_rtol)
    length = scene.beam.length
    out = {"scene": name, "reference_check_m": check_m, "scan": [], "needed": [], "choice": []}
    if scene.solver.method != "eliminate":  # the one-step integrators take the implicit forms
        for rtol in RTOLS:
            row = {**bathe(rtol, length), **_timed(runner, bathe(rtol, length), reference, scene)}
            out["scan"].append(row)
            log(f"{name} bathe rtol {rtol:.1e}: {row['error_m'] or math.inf:.2e} m, "
                f"{(row['cpu_s'] or math.inf) * 1e3:.1f} ms, {row['steps']} steps")
        for accuracy in ACCURACIES:
            row = largest_rtol(out["scan"], accuracy)
            out["needed"].append({"accuracy_m": accuracy, "rtol": row and row["rtol"],
                                  "K": row and accuracy / (length * row["rtol"] ** (2 / 3))})
    for accuracy in ACCURACIES:
        at = _at(path, overrides, accuracy)
        chosen = integrator_for(at)
        row = {"accuracy_m": accuracy, "chosen": chosen}
        others = ("ida",) if at.solver.method == "eliminate" else ("ida", "bathe")
        for integrator in others:
            options = SolverOptions.of(at, integrator=integrator)
            setting = {k: getattr(options, k) for k in
                       ("integrator", "max_order", "rtol", "atol", "atol_v")}
            row[integrator] = {**setting, **_timed(runner, setting, reference, scene)}
        out["choice"].append(row)
        log(f"{name} {accuracy:.0e} m: chosen {chosen}; " + "; ".join(
            f"{k} {row[k]['error_m'] or math.inf:.2e} m {(row[k]['cpu_s'] or math.inf) * 1e3:.1f} ms"
            for k in others))
    return out


def chosen_now(name: str, accuracy: float) -> str:
    """The integrator the current mapping chooses for scene ``name`` at ``accuracy`` (m): the
    stored runs of both integrators stay valid when the rule moves (it is a function of the
    scene alone)."""
    path, overrides, _ = scenes([name])[name]
    return integrator_for(_at(path, overrides, accuracy))


def _at(path, overrides, accuracy: float):
    """The scene with only ``solver.accuracy`` set among the chosen keys."""
    if overrides:
        return load_scene(path, overrides=[*overrides, f"solver.accuracy={accuracy}"])
    return accuracy_calibration.scene_at(path, accuracy)


def markdown(data: list[dict]) -> str:
    """The choice table: per scene and accuracy, each integrator's error and CPU, the one the
    current mapping chooses in bold, and the K adaptive Bathe needed."""
    lines = ["| scene | accuracy (m) | IDA (its mapping) | Bathe (its mapping) | chosen | "
             "Bathe K needed |", "|---|---|---|---|---|---|"]
    for d in data:
        needed = {n["accuracy_m"]: n["K"] for n in d["needed"]}
        for row in d["choice"]:
            a = row["accuracy_m"]
            row = {**row, "chosen": chosen_now(d["scene"], a)}
            cells = []
            for k in ("ida", "bathe"):
                r = row.get(k)
                if r is None:
                    cells.append("-")
                    continue
                ok = r["error_m"] is not None and r["error_m"] <= a
                text = (f"{r['error_m']:.1e} m, {r['cpu_s'] * 1e3:.0f} ms"
                        if r["error_m"] is not None and r["cpu_s"] is not None else "failed")
                text += "" if ok else " (missed)"
                cells.append(f"**{text}**" if k == row["chosen"] else text)
            k_needed = needed.get(a)
            lines.append(f"| {d['scene']} | {a:.0e} | {cells[0]} | {cells[1]} | {row['chosen']} "
                         f"| {'-' if k_needed is None else f'{k_needed:.1f}'} |")
    return "\n".join(lines)


def fronts(data: list[dict], names=("pendulum", "pendulum_96el")) -> str:
    """Work-precision fronts of both integrators: per scene of ``names`` and accuracy, the least
    CPU of any scanned setting within it, IDA's from the stored scans of
    :mod:`benchmarks.accuracy_scan` (``benchmarks/data/accuracy_scan/NAME.json``: every form,
    BDF order and tolerance of its grid), Bathe's from this study's scan (adaptive, rtol)."""
    lines = ["| scene | accuracy (m) | IDA: least CPU (setting, steps) | Bathe: least CPU (rtol, "
             "steps) | Bathe / IDA |", "|---|---|---|---|---|"]
    by_name = {d["scene"]: d for d in data}
    for name in names:
        scan_file = accuracy_calibration.SCANS / f"{name}.json"
        if name not in by_name or not scan_file.exists():
            continue
        ida_rows = json.loads(scan_file.read_text())["rows"]
        for accuracy in ACCURACIES:
            ida = accuracy_scan.cheapest(ida_rows, accuracy)
            bathe_row = accuracy_scan.cheapest(by_name[name]["scan"], accuracy)
            cells = [f"{ida['cpu_s'] * 1e3:.0f} ms (BDF-{ida['max_order']}, rtol "
                     f"{ida['rtol']:.1e}, {ida['steps']})" if ida else "-",
                     f"{bathe_row['cpu_s'] * 1e3:.0f} ms ({bathe_row['rtol']:.1e}, "
                     f"{bathe_row['steps']})" if bathe_row else "-"]
            ratio = f"{bathe_row['cpu_s'] / ida['cpu_s']:.2f}" if ida and bathe_row else "-"
            lines.append(f"| {name} | {accuracy:.0e} | {cells[0]} | {cells[1]} | {ratio} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", nargs="*", default=None)
    p.add_argument("--json", default=None)
    p.add_argument("--markdown", action="store_true", help="the tables of the stored data")
    p.add_argument("--merge", action="store_true",
                   help="replace only the scenes run in the stored data, keep the others")
    args = p.parse_args(argv)
    if args.markdown:
        data = json.loads(JSON_OUT.read_text())["scenes"]
        print(markdown(data) + "\n\n" + fronts(data))
        return
    prov = provenance.envelope(provenance.command("benchmarks.onestep_accuracy", argv))
    data = [{**study(name, *spec), "commit": prov["commit"]}
            for name, spec in scenes(args.scenes).items()]
    out = provenance.output(args.json, JSON_OUT)
    if args.merge and out.exists():  # each scene keeps the commit it was measured at
        stored = json.loads(out.read_text())
        run = {d["scene"] for d in data}
        kept = [{"commit": stored["provenance"]["commit"], **d} for d in stored["scenes"]
                if d["scene"] not in run]
        data = [d for name in scenes() for d in (*data, *kept) if d["scene"] == name]
    provenance.write_json(out, {"scenes": data}, prov)
    print(markdown(data) + "\n\n" + fronts(data))


if __name__ == "__main__":
    main()
