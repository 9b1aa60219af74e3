"""What co-simulating through the FMU costs: 1 s of the default pendulum, three ways.

::

    pin  o===========================================o  tip     the embedded default scene:
       root (0, 0)   12 shear elements, L = 1.2 m                 E = 0.7 MPa, released from rest

1. ``direct``: :func:`ancf_core.simulate.simulate`, the scene's method (index-1 DAE on IDAS) in
   one integration with outputs every dt_out = 0.01 s;
2. ``stepper``: :class:`ancf_core.stepper.Stepper` in this process, one call per communication
   step: the FMU's step engine (eliminated-constraint ODE on CVODES) and its restarts, without
   FMI;
3. ``fmu``: the FMU built from the scene, driven by an fmpy ``FMU2Slave`` loop (doStep and a
   getReal of every output per step): (2) plus pythonfmu's C wrapper and the FMI calls.

each at communication steps of 1e-3 s and 1e-2 s (the direct run has no communication step).
Wall times in seconds of the time stepping only: building the model and the integrator (the
FMU's initialisation) is reported separately as ``setup``. The difference (3) - (2) is the FMI
overhead, (2) - (1) that of restarting the integrator at every communication point (plus the
change of DAE form and solver).

Run: ``PYTHONPATH=$PWD python benchmarks/fmu_overhead.py [--steps 1e-3 1e-2] [--t-end 1]
[--rtol R --atol A]`` (default: the scene's tolerances);
about 3 minutes on two cores, most of it the 1e-3 s runs. Prints a Markdown table; its numbers
are quoted in ``docs/fmu.md``.
"""

from __future__ import annotations

import argparse
import platform
import shutil
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ancf_core.model import build_model
from ancf_core.scene import load_scene
from ancf_core.simulate import simulate
from ancf_core.stepper import Stepper
from fmu.build import build_fmu


def run_direct(scene) -> dict:
    start = time.perf_counter()
    model = build_model(scene)
    built = time.perf_counter()
    results = simulate(scene, model=model, progress=False)
    done = time.perf_counter()
    s = results.stats
    return {"setup": built - start + s.get("build_cpu_time", 0.0),
            "run": done - built - s.get("build_cpu_time", 0.0),
            "tip": (results["tip_x"][-1], results["tip_y"][-1]), "steps": None}


def run_stepper(scene, h: float) -> dict:
    start = time.perf_counter()
    stepper = Stepper(build_model(scene))
    built = time.perf_counter()
    for _ in range(int(round(scene.solver.t_end / h))):
        stepper.step(h)
        stepper.outputs()
    done = time.perf_counter()
    y = stepper.outputs()
    names = stepper.model.output_names
    return {"setup": built - start, "run": done - built, "steps": stepper.steps,
            "tip": (y[names.index("tip_x")], y[names.index("tip_y")])}


def run_fmu(path: Path, t_end: float, h: float) -> dict:
    md = read_model_description(str(path))
    folder = extract(str(path))
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    names = [v.name for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, instanceName="beam",
                    modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        start = time.perf_counter()
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        built = time.perf_counter()
        n = int(round(t_end / h))
        for k in range(n):
            fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            y = fmu.getReal(outputs)
        done = time.perf_counter()
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)
    return {"setup": built - start, "run": done - built, "steps": n,
            "tip": (y[names.index("tip_x")], y[names.index("tip_y")])}


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=float, nargs="+", default=[1e-3, 1e-2],
                        help="communication steps (s)")
    parser.add_argument("--t-end", type=float, default=1.0, help="simulated time (s)")
    parser.add_argument("--rtol", type=float, default=None, help="default: the scene's")
    parser.add_argument("--atol", type=float, default=None, help="default: the scene's")
    args = parser.parse_args(argv)
    overrides = [f"solver.t_end={args.t_end}"]
    overrides += [f"solver.{k}={v}" for k, v in (("rtol", args.rtol), ("atol", args.atol)) if v]
    scene = load_scene(None, overrides=overrides)
    with tempfile.TemporaryDirectory(prefix="fmu_overhead_") as tmp:
        fmu_path = build_fmu(None, Path(tmp) / "pendulum.fmu", overrides=overrides)
        # warm-up: a first run of a structure compiles its libraries (solver.compiled = "auto");
        # that one-off cost is not the cost of co-simulating, so every mode runs once before
        short = load_scene(None, overrides=[*overrides, "solver.t_end=0.01"])
        first = time.perf_counter()
        run_direct(short), run_stepper(short, 0.01), run_fmu(fmu_path, 0.01, 0.01)
        print(f"warm-up (compiles each library on a first run): {time.perf_counter() - first:.2f} s")
        rows = [{"mode": "direct", "h": None, **run_direct(scene)}]
        for h in args.steps:
            rows.append({"mode": "stepper", "h": h, **run_stepper(scene, h)})
            rows.append({"mode": "fmu", "h": h, **run_fmu(fmu_path, args.t_end, h)})
    direct = rows[0]["run"]
    print(f"{scene.beam.elements} {scene.beam.element} elements, {args.t_end:g} s simulated, "
          f"rtol {scene.solver.rtol:g}, atol {scene.solver.atol:g}; casadi {casadi.__version__}, "
          f"Python {platform.python_version()}, {platform.machine()}\n")
    print("| mode | communication step (s) | setup (s) | time stepping (s) | per step (ms) "
          "| x direct | tip at t_end (m) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        per = f"{1e3 * r['run'] / r['steps']:.1f}" if r["steps"] else "-"
        h = f"{r['h']:g}" if r["h"] else "-"
        tip = f"({r['tip'][0]:.6f}, {r['tip'][1]:.6f})"
        print(f"| {r['mode']} | {h} | {r['setup']:.2f} | {r['run']:.2f} | {per} "
              f"| {r['run'] / direct:.1f} | {tip} |")
    tips = np.array([r["tip"] for r in rows])
    print(f"\nlargest tip difference to the direct run: {np.max(np.abs(tips - tips[0])):.2e} m")
    return rows


if __name__ == "__main__":
    main()
