"""Velocity tolerance on the damped steel cantilevers: CPU and tip error of IDAS settings.

The two cantilever scenes (steel, Kelvin-Voigt damping beta = 2e-3 s, 10 shear elements,
t in [0, 0.5] s) at the default tolerances and with looser velocity tolerances ``atol_v``. Error:
the largest tip distance over the output times from the same scene at rtol 1e-9, atol 1e-11,
atol_v 1e-9 (checked against rtol 1e-10). CPU: ``simulate`` with compiled code, model prebuilt,
the least of two rounds. Writes ``benchmarks/data/damped_steel.json``.

    python -m benchmarks.damped_steel [--quick] [--json FILE]

``--quick``: the tip-moment scene, two settings, one round; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate

from benchmarks import provenance

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("cantilever_tip_moment", "cantilever_tip_force")
DEFAULTS = {"rtol": 1e-5, "atol": 1e-7, "atol_v": 0.0}  # SolverSpec's, whatever the scene sets
SETTINGS = [{}, {"atol_v": 1e-6}, {"atol_v": 1e-5}, {"atol_v": 1e-4},
            {"rtol": 1e-6, "atol": 1e-8}, {"rtol": 1e-6, "atol": 1e-8, "atol_v": 1e-6}]
REFERENCE = {"rtol": 1e-9, "atol": 1e-11, "atol_v": 1e-9}
CHECK = {"rtol": 1e-10, "atol": 1e-12, "atol_v": 1e-10}


def tip_distance(a, b) -> float:
    """Largest tip distance (m) between two runs over their output times."""
    return float(np.hypot(a["tip_x"] - b["tip_x"], a["tip_y"] - b["tip_y"]).max())


def study(name: str, rounds: int = 2, settings=SETTINGS) -> dict:
    """Reference, check and every setting of one scene."""
    scene = load_scene(ROOT / "examples" / "scenes" / f"{name}.toml")
    model = build_model(scene)

    def run(solver: dict):
        s = replace(scene, solver=replace(scene.solver, **{**DEFAULTS, **solver}))
        best, r = float("inf"), None
        for _ in range(rounds):
            c = time.process_time()
            r = simulate(s, SolverOptions.of(s, compiled=True), model=model, progress=False)
            best = min(best, time.process_time() - c)
        return r, best

    ref, _ = run(REFERENCE)
    chk, _ = run(CHECK)
    rows = []
    for setting in settings:
        r, cpu = run(setting)
        rows.append({"setting": {**DEFAULTS, **setting}, "cpu_s": cpu, "steps": int(r.stats["nsteps"]),
                     "error_test_failures": int(r.stats["netfails"]), "error_m": tip_distance(r, ref)})
        print(f"{name:24s} {rows[-1]['setting']}  CPU {cpu:6.2f} s  steps {rows[-1]['steps']:6d}  "
              f"failures {rows[-1]['error_test_failures']:6d}  error {rows[-1]['error_m']:.2e} m", flush=True)
    return {"reference": REFERENCE, "check": CHECK, "check_difference_m": tip_distance(ref, chk),
            "rows": rows}


def main(argv=None) -> dict:
    """Run every scene (or the quick subset); write the JSON with its provenance."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one scene, two settings, one round")
    p.add_argument("--json", default=None, help="default benchmarks/data/damped_steel.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.damped_steel", argv))
    scenes, rounds, settings = ((SCENES[:1], 1, SETTINGS[::3]) if args.quick
                                else (SCENES, 2, SETTINGS))
    out = {"scenes": {name: study(name, rounds, settings) for name in scenes}}
    path = provenance.output(args.json, provenance.DATA / "damped_steel.json", args.quick)
    if path:
        provenance.write_json(path, out, prov, indent=2)
    return out


if __name__ == "__main__":
    main()
