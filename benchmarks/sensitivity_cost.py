"""What do exact sensitivities cost against a plain run, and how close are they to differences?

The default pendulum (12 shear elements, 1 s), undamped and damped (Kelvin-Voigt 0.02 s with
``solver.atol_v = 1e-5``, the identification example's case):

- CPU of a plain ``simulate()`` (the compiled engine, libraries cached; best of 3) against
  ``simulate(..., sensitivities=keys)`` for one and two keys (the plain run plus the IDAS
  forward-sensitivity integration through CasADi, interpreted);
- the sensitivities at the scene's tolerances and at rtol 1e-8 against central differences of
  plain runs at rtol 1e-10 (relative step 1e-4): the largest deviation over time of each key's
  tip_x, tip_y, pin_fy and energy_kinetic columns, relative to the column's largest value.

    python -m benchmarks.sensitivity_cost [--quick] [--json FILE]

About 3 minutes on two cores (166 s measured; ``--quick``: 0.2 s of motion, writes only with
``--json``).
Writes ``benchmarks/data/sensitivity_cost.json``; docs/sweeps.md, "Exact sensitivities", quotes it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ancf_core.scene import load_scene
from ancf_core.simulation import simulate
from ancf_core.studies.parameter_keys import column_name, parameter_values

from benchmarks import provenance

DATA = Path(__file__).resolve().parent / "data" / "sensitivity_cost.json"
CASES = {"undamped": [], "damped": ["material.damping=0.02", "solver.atol_v=1e-5"]}
KEYS = (["material.E"], ["material.E", "gravity.g"])
# not energy_total: undamped it is 0 for every parameter value (the start is at rest in the
# reference configuration), so both sides of the comparison are integration noise
COLUMNS = ("tip_x", "tip_y", "pin_fy", "energy_kinetic")
STEP = 1e-4  # relative step of the central differences
# tolerances of the differenced runs; atol_v at 100 atol, as the damped case's
REFERENCE = ["solver.rtol=1e-10", "solver.atol=1e-12", "solver.atol_v=1e-10"]
TIGHT = ["solver.rtol=1e-8", "solver.atol=1e-10", "solver.atol_v=1e-8"]


def _cpu(scene, **kwargs):
    start = time.process_time()
    results = simulate(scene, progress=False, **kwargs)
    return time.process_time() - start, results


def cost(overrides) -> dict:
    """CPU (s) of the plain run and of runs with sensitivities to one and two keys."""
    scene = load_scene(None, overrides=overrides)
    simulate(scene, progress=False)  # compiles the engine's library once, outside the timing
    plain = min(_cpu(scene)[0] for _ in range(3))
    row = {"plain_cpu": plain}
    for keys in KEYS:
        total, results = _cpu(scene, sensitivities=keys)
        s = results.stats["sensitivities"]
        row[f"{len(keys)}_keys"] = {"total_cpu": total, "sensitivity_cpu": s["cpu_time"],
                                    "ratio_to_plain": total / plain}
    return row


def accuracy(overrides) -> dict:
    """Largest relative deviation of the sensitivity columns from central differences."""
    keys = list(KEYS[-1])
    scene = load_scene(None, overrides=overrides)
    p0 = parameter_values(scene, keys)
    diffs = {}
    for j, key in enumerate(keys):
        runs = [simulate(load_scene(None, overrides=[*overrides, *REFERENCE,
                                                     f"{key}={float(p0[j] * (1 + s * STEP))!r}"]),
                         progress=False) for s in (1, -1)]
        diffs[key] = {c: (runs[0][c] - runs[1][c]) / (2 * STEP * p0[j]) for c in COLUMNS}
    out = {}
    for label, extra in (("scene_tolerances", []), ("rtol_1e-8", TIGHT)):
        results = simulate(load_scene(None, overrides=[*overrides, *extra]), progress=False,
                           sensitivities=keys)
        out[label] = {key: {c: float(np.abs(results[column_name(c, key)] - cd).max()
                                     / np.abs(cd).max()) for c, cd in diffs[key].items()}
                      for key in keys}
    return out


def main(argv=None) -> dict:
    """Measure the cost and the accuracy of both cases; print and write the result."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="0.2 s of motion")
    p.add_argument("--json", default=None, help="default benchmarks/data/sensitivity_cost.json")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.sensitivity_cost", argv))
    t_end = ["solver.t_end=0.2"] if args.quick else []
    result = {}
    for case, overrides in CASES.items():
        overrides = [*overrides, *t_end]
        result[case] = {"overrides": overrides, **cost(overrides),
                        "deviation_from_central_differences": accuracy(overrides)}
        c = result[case]
        print(f"{case}: plain {c['plain_cpu']:.3f} s CPU; with sensitivities to "
              + "; ".join(f"{n} key(s) {c[f'{n}_keys']['total_cpu']:.2f} s "
                          f"({c[f'{n}_keys']['ratio_to_plain']:.0f}x)" for n in (1, 2))
              + f"; deviation from central differences {c['deviation_from_central_differences']}")
    path = provenance.output(args.json, DATA, args.quick)
    if path:
        provenance.write_json(path, result, prov)
    return result


if __name__ == "__main__":
    main()
