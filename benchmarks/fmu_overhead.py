"""What co-simulating through the FMU costs, and what it costs in accuracy, side by side in one
process: 1 s of the default pendulum (and its 6- and 24-element meshes).

::

    pin  o===========================================o  tip     the embedded default scene:
       root (0, 0)   12 shear elements, L = 1.2 m                 E = 0.7 MPa, released from rest

Modes, each timed in process CPU (``time.process_time``) around the time stepping only:

1. ``direct``: :func:`ancf_core.run.simulation.simulate` (outputs every dt_out = 0.01 s);
2. ``stepper``: :class:`ancf_core.engine.stepper.Stepper` in this process, a step and the outputs per
   communication step: the FMU's engine without FMI;
3. ``fmu``: the FMU built from the scene, driven by :mod:`fmu.master` (doStep and a getReal of
   every output per step) in a fresh Python process that has not imported this project, as an
   importer runs it (the FMU then runs its bundled code): (2) plus pythonfmu's wrapper, the
   status shim, the bundle's module isolation and the FMI calls.

Accuracy at every communication point against a direct run at rtol 1e-10, atol 1e-12 with
outputs every 1 ms: the tip (m) and the pin force in units of the beam's weight m g.

A second table: the flexible arm (``examples/scenes/flexible_arm.toml``) driven by a root torque
that changes at every 1 ms step (zero-order hold of 2 sin(2 pi 3 t) N m), integrated through
the input jumps (the engine's default) and with a restart at each jump, against the same inputs
at rtol 1e-10.

Each CPU time is the least of 5 runs. Prints Markdown tables and writes
``benchmarks/data/fmu_overhead.json``; the tables are in ``docs/fmu.md``, "Cost"::

    python -m benchmarks.fmu_overhead [--elements 6 12 24] [--steps 1e-3 1e-2] [--json FILE]
    python -m benchmarks.fmu_overhead --quick     # 6 elements, h = 1e-2 s, 1 run each
    python -m benchmarks.fmu_overhead --markdown  # the tables of the stored data, no runs
    python -m benchmarks.fmu_overhead --accuracy 1e-3 --elements 12   # at solver.accuracy
    python -m benchmarks.fmu_overhead --interpreted --elements 12 --repeats 3   # no compiled code

About 4-5 minutes in full; ``--quick`` writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.stepper import Stepper
from fmu.build import build_fmu

from benchmarks import provenance

DATA = Path(__file__).resolve().parent / "data" / "fmu_overhead.json"
REFERENCE = ("solver.rtol=1e-10", "solver.atol=1e-12", "solver.dt_out=0.001")
ARM = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "flexible_arm.toml"


def weight(scene) -> float:
    """m g (N) of the beam."""
    b = scene.beam
    return scene.material.rho * b.width * b.height * b.length * scene.gravity.g


def errors(t, tip, pin, reference, scene) -> tuple[float, float]:
    """(largest tip distance (m), largest pin-force difference (m g)) against ``reference``."""
    k = np.rint(np.asarray(t) / 0.001).astype(int)
    ref_tip = np.column_stack([reference["tip_x"][k], reference["tip_y"][k]])
    ref_pin = np.column_stack([reference["pin_fx"][k], reference["pin_fy"][k]])
    return (float(np.max(np.linalg.norm(np.asarray(tip) - ref_tip, axis=1))),
            float(np.max(np.linalg.norm(np.asarray(pin) - ref_pin, axis=1)) / weight(scene)))


REPEATS = 5  # each timing is the least of this many runs: the machine's noise is one-sided


def least(run, repeats: int = REPEATS) -> dict:
    """The run of least CPU time among ``repeats`` (after one to load the libraries)."""
    run()
    return min((run() for _ in range(repeats)), key=lambda r: r["cpu"])


def run_direct(scene) -> dict:
    model = build_model(scene)
    cpu = time.process_time()
    r = simulate(scene, model=model, progress=False)
    cpu = time.process_time() - cpu
    tip = np.column_stack([r["tip_x"], r["tip_y"]])
    pin = np.column_stack([r["pin_fx"], r["pin_fy"]])
    return {"cpu": cpu, "t": r["time"], "tip": tip, "pin": pin, "steps": r.stats["nsteps"]}


def run_stepper(scene, h: float) -> dict:
    stepper = Stepper(build_model(scene), SolverOptions.of(scene))
    names = stepper.model.output_names
    cols = [names.index(n) for n in ("tip_x", "tip_y", "pin_fx", "pin_fy")]
    rows = [stepper.outputs()[cols]]
    cpu = time.process_time()
    for _ in range(int(round(scene.solver.t_end / h))):
        stepper.step(h)
        rows.append(stepper.outputs()[cols])
    cpu = time.process_time() - cpu
    rows = np.array(rows)
    t = h * np.arange(len(rows))
    return {"cpu": cpu, "t": t, "tip": rows[:, :2], "pin": rows[:, 2:],
            "steps": stepper.stats()["nsteps"], "restarts": stepper.restarts}


FMU_HOST = r"""
import json, sys, time
from fmu.master import Unpacked

path, t_end, h, repeats = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
fmu = Unpacked(path)
best = None
for k in range(repeats + 1):  # the first loads the libraries
    beam = fmu.instance("beam", logging=False)
    beam.initialize()
    cpu = time.process_time()
    out = beam.run(t_end, h)
    cpu = time.process_time() - cpu
    beam.free()
    if k and (best is None or cpu < best[0]):
        best = (cpu, out)
fmu.close()
cpu, out = best
print(json.dumps({"cpu": cpu, **{n: out[n].tolist() for n in
                                 ("time", "tip_x", "tip_y", "pin_fx", "pin_fy")}}))
"""


def run_fmu(path: Path, t_end: float, h: float, repeats: int = REPEATS,
            interpreted: bool = False) -> dict:
    """The FMU in a fresh Python process, as an importer runs it: a process that has not imported
    this project, so the FMU runs its bundled code (in this process it would run ours).
    ``interpreted``: the importer has ``ANCF_DISABLE_COMPILE=1``, as a host without a C compiler
    or without the FMU's builds of the libraries runs it (no shipped library is loaded)."""
    env = {**os.environ, "ANCF_DISABLE_COMPILE": "1"} if interpreted else None
    done = subprocess.run([sys.executable, "-c", FMU_HOST, str(path), str(t_end), str(h),
                           str(repeats)], capture_output=True, text=True, check=True, env=env)
    r = json.loads(done.stdout.strip().splitlines()[-1])
    return {"cpu": r["cpu"], "t": np.array(r["time"]),
            "tip": np.column_stack([r["tip_x"], r["tip_y"]]),
            "pin": np.column_stack([r["pin_fx"], r["pin_fy"]])}


FORMER_DEFAULTS = ("solver.rtol=1e-5", "solver.atol=1e-7")
"""The tolerances docs/fmu.md's tables were measured at (the fixed defaults before
solver.accuracy): pinned, so that a rerun measures the same settings."""


def overhead(elements: int, steps, tmp: Path, repeats: int = REPEATS,
             accuracy: float | None = None, interpreted: bool = False) -> list[dict]:
    """Rows of the direct run, the stepper and the FMU on ``elements`` elements at each
    communication step of ``steps`` (s); with ``interpreted`` also the direct run with
    ``solver.compiled = false`` and the FMU in an importer without compiled code."""
    settings = FORMER_DEFAULTS if accuracy is None else (f"solver.accuracy={accuracy!r}",)
    overrides = [f"beam.elements={elements}", "outputs.ry_norm_at=[]", *settings]
    scene = load_scene(None, overrides=overrides)
    reference = simulate(load_scene(None, overrides=[*overrides, *REFERENCE]), progress=False)
    path = build_fmu(None, tmp / f"pendulum_{elements}.fmu", overrides=overrides)
    direct = least(lambda: run_direct(scene), repeats)
    rows = [{"elements": elements, "mode": "direct", "h": None, "cpu": direct["cpu"],
             "ratio": 1.0, "steps": direct["steps"],
             **dict(zip(("tip_error", "pin_error"),
                        errors(direct["t"], direct["tip"], direct["pin"], reference, scene)))}]
    if interpreted:
        slow = load_scene(None, overrides=[*overrides, "solver.compiled=false"])
        r = least(lambda: run_direct(slow), repeats)
        rows.append({"elements": elements, "mode": "direct interpreted", "h": None,
                     "cpu": r["cpu"], "ratio": r["cpu"] / direct["cpu"], "steps": r["steps"],
                     **dict(zip(("tip_error", "pin_error"),
                                errors(r["t"], r["tip"], r["pin"], reference, scene)))})
    for h in steps:
        modes = [("stepper", lambda: least(lambda: run_stepper(scene, h), repeats)),
                 ("fmu", lambda: run_fmu(path, scene.solver.t_end, h, repeats))]
        if interpreted:
            modes.append(("fmu interpreted",
                          lambda: run_fmu(path, scene.solver.t_end, h, repeats, True)))
        for mode, run in modes:
            r = run()
            tip_error, pin_error = errors(r["t"], r["tip"], r["pin"], reference, scene)
            rows.append({"elements": elements, "mode": mode, "h": h, "cpu": r["cpu"],
                         "ratio": r["cpu"] / direct["cpu"], "steps": r.get("steps"),
                         "restarts": r.get("restarts"), "tip_error": tip_error,
                         "pin_error": pin_error})
    return rows


def torque(t: float) -> float:
    """The arm's root torque (N m) held over the step from t (s)."""
    return 2.0 * math.sin(2 * math.pi * 3.0 * t)


def arm_run(overrides, h: float, restart: bool) -> dict:
    scene = load_scene(ARM, overrides=overrides)
    stepper = Stepper(build_model(scene), SolverOptions.of(scene),
                      restart_on_input_change=restart)
    names = stepper.model.output_names
    cols = [names.index("tip_x"), names.index("tip_y")]
    tips = [stepper.outputs()[cols]]
    cpu = time.process_time()
    for k in range(int(round(scene.solver.t_end / h))):
        stepper.step(h, [torque(k * h)])
        tips.append(stepper.outputs()[cols])
    return {"cpu": time.process_time() - cpu, "tip": np.array(tips),
            "steps": stepper.stats()["nsteps"], "restarts": stepper.restarts,
            "retries": stepper.retries}


def input_jumps(h: float = 1e-3, repeats: int = REPEATS) -> list[dict]:
    reference = arm_run(["solver.rtol=1e-10", "solver.atol=1e-12"], h, restart=False)
    rows = []
    for restart in (False, True):
        r = least(lambda: arm_run([], h, restart), repeats)
        error = float(np.max(np.linalg.norm(r["tip"] - reference["tip"], axis=1)))
        rows.append({"policy": "restart" if restart else "integrate through", "cpu": r["cpu"],
                     "steps": r["steps"], "restarts": r["restarts"], "retries": r["retries"],
                     "tip_error": error})
    return rows


def markdown(result: dict) -> str:
    """The tables of docs/fmu.md, "Cost", from a result (or the stored JSON)."""
    lines = ["| elements | mode | communication step (s) | CPU (s) | x direct | tip error (m) "
             "| pin force error (m g) |", "|---|---|---|---|---|---|---|"]
    for r in result["overhead"]:
        h = f"{r['h']:g}" if r["h"] else "-"
        lines.append(f"| {r['elements']} | {r['mode']} | {h} | {r['cpu']:.3f} | {r['ratio']:.2f} "
                     f"| {r['tip_error']:.1e} | {r['pin_error']:.1e} |")
    if not result.get("input_jumps"):
        return "\n".join(lines)
    lines += ["", "| at an input jump | CPU (s) | restarts | retries | tip error (m) |",
              "|---|---|---|---|---|"]
    for r in result["input_jumps"]:
        lines.append(f"| {r['policy']} | {r['cpu']:.2f} | {r['restarts']} | {r['retries']} "
                     f"| {r['tip_error']:.1e} |")
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[6, 12, 24])
    parser.add_argument("--steps", type=float, nargs="+", default=[1e-3, 1e-2],
                        help="communication steps (s)")
    parser.add_argument("--markdown", action="store_true",
                        help="only print the tables of the stored JSON (no runs)")
    parser.add_argument("--quick", action="store_true",
                        help="6 elements, h = 1e-2 s, one timed run each; writes only with --json")
    parser.add_argument("--accuracy", type=float, default=None,
                        help="solver.accuracy (m) instead of the pinned former defaults; "
                             "no input-jump table; default file fmu_overhead_accuracy_<m>.json")
    parser.add_argument("--repeats", type=int, default=REPEATS,
                        help=f"timed runs per figure, the least kept (default {REPEATS})")
    parser.add_argument("--interpreted", action="store_true",
                        help="also the direct run and the FMU without compiled code; no "
                             "input-jump table; default file fmu_overhead_interpreted.json")
    parser.add_argument("--json", default=None, help=f"default {DATA.relative_to(provenance.ROOT)}")
    args = parser.parse_args(argv)
    if args.accuracy is not None and not args.accuracy > 0.0:
        parser.error(f"--accuracy {args.accuracy!r}: a length in m above 0")
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: at least 1")
    if args.markdown:
        result = json.loads(Path(args.json or DATA).read_text())
        print(markdown(result))
        return result
    prov = provenance.envelope(provenance.command("benchmarks.fmu_overhead", argv),
                               extra=("pythonfmu", "fmpy"))
    elements, steps, repeats = (([6], [1e-2], 1) if args.quick
                                else (args.elements, args.steps, args.repeats))
    with tempfile.TemporaryDirectory(prefix="fmu_overhead_") as tmp:
        rows = [row for n in elements
                for row in overhead(n, steps, Path(tmp), repeats, args.accuracy, args.interpreted)]
    plain = args.accuracy is None and not args.interpreted
    jumps = input_jumps(repeats=repeats) if plain else []
    result = provenance.stamped({"overhead": rows, "input_jumps": jumps,
                                 "accuracy": args.accuracy}, prov)
    default = DATA if plain else DATA.with_name(
        f"fmu_overhead_accuracy_{args.accuracy:g}.json" if args.accuracy is not None
        else "fmu_overhead_interpreted.json")
    path = provenance.output(args.json, default, args.quick)
    if path:
        provenance.write_json(path, result, prov)
    print(markdown(result))
    print(f"\n{result['provenance']}")
    return result


if __name__ == "__main__":
    main()
