"""The FMU inside a control loop (issue 31, item 1): a PD law on the tip recomputes the root
torque at every 1 ms communication step through fmpy, for 1 s, with the integrator
``solver.accuracy`` chooses for this scene (adaptive Bathe: it has FMU inputs), with IDA and with
Bathe's scheme at a fixed step.

::

    pin  o=====================================o  tip    examples/scenes/pendulum_root_torque.toml
      ^  root_torque = -k (phi + pi/2) - c phi'     6 cable elements, E = 1e8 Pa, 1 s
      |  (examples/cosim_fmpy.py's law, k = c = 10), phi = atan2(tip_y, tip_x)

Modes, each the least of ``--repeats`` process-CPU timings of the stepping alone:

- ``loop``: the FMU driven by :mod:`fmu.master` in a fresh Python process that has not imported
  this project (as :mod:`benchmarks.fmu_overhead` runs it), the torque set before every step;
- ``held``: the same FMU and process, the torque held at 0 N m (set once);
- ``direct``: :func:`ancf_core.run.simulation.simulate` of the scene in this process (torque 0).

With ``--all-inputs`` the same on the default pendulum (12 shear elements) with all three FMU
inputs, each changed every step: the root torque by :func:`open_loop_torque`, the pivot's
accelerations ``pivot_ax``, ``pivot_ay`` (m/s^2) by :func:`pivot_law` (held: all three at 0),
the issue's "at most 2x its held-input cost"; written to
``benchmarks/data/fmu_loop_all_inputs.json``.

Prints the ratios the issue targets (loop / held <= 2, held / direct <= 1.3), the loop's tip
at 1 s against the same loop on an FMU built with IDA at rtol 1e-10, and the engine's counters
(steps, residuals, factorisations) of the loop and the held torque on the Stepper in this
process (the same law and steps, no timing), and of the loop's own inputs replayed with each
value held over 10 and 50 steps (what the motion the loop drives costs with fewer changes). Writes
``benchmarks/data/fmu_loop.json``; the table is in docs/fmu.md, "Inputs that change every
step"::

    python -m benchmarks.fmu_loop [--bathe-step 1e-3] [--repeats 3] [--json FILE]
    python -m benchmarks.fmu_loop --all-inputs     # the default pendulum, three inputs
    python -m benchmarks.fmu_loop --markdown    # the table of the stored data, no runs

About 3 minutes (five FMU builds).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.stepper import Stepper
from ancf_core.model.build import build_model
from ancf_core.run.simulation import simulate
from ancf_core.scene import load_scene
from fmu.build import build_fmu

from benchmarks import provenance

DATA = Path(__file__).resolve().parent / "data" / "fmu_loop.json"
DATA_ALL = DATA.with_name("fmu_loop_all_inputs.json")
SCENE = Path(__file__).resolve().parents[1] / "examples" / "scenes" / "pendulum_root_torque.toml"
ALL_INPUTS = ["fmu.inputs=['root_torque', 'pivot_ax', 'pivot_ay']"]  # on the default scene
T_END, H = 1.0, 1e-3  # s
REPLAY_HOLDS = (10, 50)  # communication steps over which run_counts' replays hold the inputs
REFERENCE = ["solver.integrator='ida'", "solver.rtol=1e-10", "solver.atol=1e-12",
             "solver.max_steps=1000000"]

HOST = r"""
import json, math, sys, time
from fmu.master import Unpacked

path, t_end, h, repeats, mode, names = (sys.argv[1], float(sys.argv[2]), float(sys.argv[3]),
                                        int(sys.argv[4]), sys.argv[5], sys.argv[6].split(","))


W = 4.0 * math.pi  # rad/s, pivot_law's


def pd(t, y):  # examples/cosim_fmpy.py's law, k = c = 10 N m/rad, N m s/rad; with three
    # inputs open_loop's torque and pivot_law's accelerations instead
    x, z, vx, vz = y["tip_x"], y["tip_y"], y["tip_vx"], y["tip_vy"]
    if len(names) == 1:
        phi = math.atan2(z, x)
        return {"root_torque": -10.0 * (phi + math.pi / 2)
                - 10.0 * (x * vz - z * vx) / (x * x + z * z)}
    a = W * W * math.cos(W * t)
    return {"root_torque": 2.0 * math.sin(6.0 * math.pi * t), "pivot_ax": 0.01 * a,
            "pivot_ay": 0.005 * a}


fmu = Unpacked(path)
best = None
for k in range(repeats + 1):  # the first loads the libraries
    beam = fmu.instance("beam", logging=False)
    beam.initialize()
    cpu = time.process_time()
    out = beam.run(t_end, h, inputs={name: 0.0 for name in names},
                   controller=pd if mode == "loop" else None)
    cpu = time.process_time() - cpu
    beam.free()
    if k and (best is None or cpu < best[0]):
        best = (cpu, out)
fmu.close()
cpu, out = best
print(json.dumps({"cpu": cpu, "tip": [out["tip_x"][-1], out["tip_y"][-1]]}))
"""


def run_fmu(path: Path, mode: str, repeats: int, names=("root_torque",)) -> dict:
    """{"cpu": s, "tip": [x, y] m at T_END} of ``mode`` ("loop" or "held") in a fresh process,
    the FMU's inputs ``names`` set by the law (loop) or held at 0."""
    done = subprocess.run([sys.executable, "-c", HOST, str(path), str(T_END), str(H),
                           str(repeats), mode, ",".join(names)], capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def run_direct(overrides, repeats: int, scene_path=SCENE) -> float:
    """Least CPU (s) of ``simulate`` of the scene over T_END (inputs 0) in this process."""
    scene = load_scene(scene_path, overrides=[*overrides, f"solver.t_end={T_END}"])
    model = build_model(scene)
    simulate(scene, model=model, progress=False)  # loads the library
    best = np.inf
    for _ in range(repeats):
        cpu = time.process_time()
        simulate(scene, model=model, progress=False)
        best = min(best, time.process_time() - cpu)
    return best


def pd_law(y: dict) -> float:
    """The HOST's PD law (N m) from the outputs ``y`` (by name)."""
    x, z, vx, vz = y["tip_x"], y["tip_y"], y["tip_vx"], y["tip_vy"]
    phi = math.atan2(z, x)
    return -10.0 * (phi + math.pi / 2) - 10.0 * (x * vz - z * vx) / (x * x + z * z)


PIVOT_W = 4.0 * math.pi  # rad/s: the pivot moves at 2 Hz


def open_loop_torque(t: float) -> float:
    """The root torque (N m) of the three-input case over the step from ``t`` (s): 2 N m at
    3 Hz (benchmarks.fmu_overhead's arm torque). Open loop: the PD law on the tip, stable on
    the stiff 6-element arm, drives the soft default pendulum unstable (its rate term reads the
    whipping tip: -96 N m after 0.2 s)."""
    return 2.0 * math.sin(6.0 * math.pi * t)


def pivot_law(t: float) -> tuple[float, float]:
    """The HOST's pivot accelerations (m/s^2) over the step from ``t`` (s): those of a pivot
    started at rest that moves by (1 - cos(w t)) (0.01, 0.005) m, w = :data:`PIVOT_W` (1.6 and
    0.8 m/s^2 at most), a new value every step; bounded, so that the PD law's tip angle about the
    origin stays near the angle about the pivot."""
    a = PIVOT_W * PIVOT_W * math.cos(PIVOT_W * t)
    return 0.01 * a, 0.005 * a


def run_counts(overrides, scene_path=SCENE) -> dict:
    """The engine's counters (``Stepper.stats()``) over T_END of the loop and of the held
    inputs, the same laws and steps as the FMU in this process: where a change's cost goes.
    Also ``replay_<k>``: the loop's own inputs replayed, each held over k steps (k in
    :data:`REPLAY_HOLDS`): the motion the loop drives, with 1/k of its input changes."""
    scene = load_scene(scene_path, overrides=list(overrides))
    model = build_model(scene)
    names = [d.name for d in model.inputs]
    counts, history = {}, []
    for mode in ("loop", "held"):
        stepper = Stepper(model, SolverOptions.of(scene))
        stepper.set_inputs([0.0] * len(names))
        for k in range(round(T_END / H)):
            y = dict(zip(model.output_names, stepper.outputs()))
            ax, ay = pivot_law(k * H)
            torque = pd_law(y) if len(names) == 1 else open_loop_torque(k * H)
            u = {"root_torque": torque, "pivot_ax": ax, "pivot_ay": ay}
            if mode == "loop":
                history.append([u[n] for n in names])
            stepper.step(H, history[-1] if mode == "loop" else None)
        counts[mode] = stepper.stats()
    for hold in REPLAY_HOLDS:
        stepper = Stepper(model, SolverOptions.of(scene))
        stepper.set_inputs([0.0] * len(names))
        for k, u in enumerate(history):
            stepper.step(H, history[k - k % hold])
        counts[f"replay_{hold}"] = stepper.stats()
    return counts


def measure(bathe_step: float, repeats: int, tmp: Path, all_inputs: bool = False) -> dict:
    """Rows of IDA and Bathe: loop, held and direct CPU, their ratios, the loop's tip error;
    ``all_inputs``: on the default pendulum with its three inputs, else the root-torque scene."""
    scene_path, base = (None, ALL_INPUTS) if all_inputs else (SCENE, [])
    names = ("root_torque", "pivot_ax", "pivot_ay") if all_inputs else ("root_torque",)
    span = [*base, f"solver.t_end={T_END}"]  # the FMUs' own span, which the accuracy's rtol reads
    reference = run_fmu(build_fmu(scene_path, tmp / "reference.fmu",
                                  overrides=[*REFERENCE, *span]), "loop", 1, names)
    cases = {"accuracy's choice (bathe, adaptive)": [],
             "ida": ["solver.integrator='ida'"],
             f"bathe h={bathe_step:g}": ["solver.integrator='bathe'",
                                         f"solver.step={bathe_step!r}"]}
    rows = []
    for k, (name, overrides) in enumerate(cases.items()):
        overrides = [*overrides, *span]
        path = build_fmu(scene_path, tmp / f"case{k}.fmu", overrides=overrides)
        loop = run_fmu(path, "loop", repeats, names)
        held = run_fmu(path, "held", repeats, names)
        direct = run_direct(overrides, repeats, scene_path)
        counts = run_counts(overrides, scene_path)
        rows.append({"integrator": name, "loop": loop["cpu"], "held": held["cpu"],
                     "counts_loop": counts["loop"], "counts_held": counts["held"],
                     "counts_replay": {k: v for k, v in counts.items() if k.startswith("replay")},
                     "direct": direct, "loop_per_held": loop["cpu"] / held["cpu"],
                     "held_per_direct": held["cpu"] / direct,
                     "tip_error": float(np.linalg.norm(np.subtract(loop["tip"],
                                                                   reference["tip"])))})
    return {"rows": rows, "reference_tip": reference["tip"]}


def markdown(result: dict) -> str:
    lines = ["| integrator | loop (s) | held (s) | direct (s) | loop / held | held / direct "
             "| loop tip error at 1 s (m) |", "|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['integrator']} | {r['loop']:.3f} | {r['held']:.3f} | "
                     f"{r['direct']:.4f} | {r['loop_per_held']:.2f} | "
                     f"{r['held_per_direct']:.2f} | {r['tip_error']:.2g} |")
    return "\n".join(lines)


def main(argv=None) -> dict:
    """Run (or, with --markdown, print the stored table); returns the result."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bathe-step", type=float, default=1e-3, help="s (default 1e-3)")
    parser.add_argument("--repeats", type=int, default=3, help="timings per mode (least kept)")
    parser.add_argument("--json", default=None, help=f"default {DATA.relative_to(provenance.ROOT)}")
    parser.add_argument("--markdown", action="store_true", help="print the stored table")
    parser.add_argument("--all-inputs", action="store_true",
                        help="the default pendulum with its three inputs changed every step")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: at least 1")
    if not args.bathe_step > 0:
        parser.error(f"--bathe-step {args.bathe_step}: must be > 0 s")
    data = DATA_ALL if args.all_inputs else DATA
    if args.markdown:
        result = json.loads(Path(args.json or data).read_text())
        print(markdown(result))
        return result
    prov = provenance.envelope(provenance.command("benchmarks.fmu_loop", argv),
                               extra=("pythonfmu", "fmpy"))
    with tempfile.TemporaryDirectory(prefix="fmu_loop_") as tmp:
        result = provenance.stamped(measure(args.bathe_step, args.repeats, Path(tmp),
                                            args.all_inputs), prov)
    path = provenance.output(args.json, data)
    if path:
        provenance.write_json(path, result, prov)
    print(markdown(result))
    for r in result["rows"]:
        print(f"{r['integrator']}: engine counters loop {r['counts_loop']}, held "
              f"{r['counts_held']}, the loop's inputs replayed {r['counts_replay']}")
    print(f"\n{result['provenance']}")
    return result


if __name__ == "__main__":
    main()
