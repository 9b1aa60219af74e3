"""Does the rest-to-rest call converge on tasks it was not tuned on? Twenty slews of the cable
arm, and one task again with E x (1 + 1e-12).

::

     tau  o===========o  turned by 15 to 180 degrees in 2 to 8 first-mode periods,
    pin                  |tau| free or <= 0.8 of the rigid optimum's peak, 2 to 8 elements

Each task is :func:`ancf_core.control.rest_to_rest.rest_to_rest` on ``examples/scenes/flexible_arm_cable.toml``
with the call's defaults (40 intervals of Radau IIA(5)): converged or not, IPOPT iterations, wall
time, int tau^2 over the rigid optimum, and the residual vibration of the optimal and of the
rigid-optimal torque re-simulated by the project's integrator (their ratio is the issue's
criterion, >= 10). The first task is then solved with Young's modulus changed by 1e-12
(relative): a robust NLP takes about the same iterations.

    python -m benchmarks.ocp_tasks [--quick] [--json FILE] [--markdown]

About 20 minutes on two cores. Writes ``benchmarks/data/ocp_tasks.json``; ``--markdown`` prints
the table of docs/optimal_control.md, "Twenty tasks", from that file. ``--quick``: the first two
tasks, 20 intervals of degree 3; writes only with ``--json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from ancf_core.control.ocp import elastic_modes, ocp_model, pin_inertia
from ancf_core.control.rest_to_rest import rest_to_rest
from ancf_core.scene import load_scene

from benchmarks import provenance

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "scenes" / "flexible_arm_cable.toml"
DATA = ROOT / "benchmarks" / "data" / "ocp_tasks.json"
BOUND_SHARE = 0.8  # a torque bound at this share of the unbounded rigid optimum's peak
# (elements, angle in degrees, T in first-mode periods, bounded)
TASKS = [
    (2, 90, 4, False), (2, 15, 4, False), (2, 45, 4, False), (2, 135, 4, False),
    (2, 180, 4, False), (2, 90, 2, False), (2, 90, 8, False), (2, 45, 4, True),
    (2, 90, 4, True), (2, 180, 4, True), (2, 90, 2, True), (2, 90, 8, True),
    (4, 15, 4, False), (4, 90, 4, False), (4, 180, 4, False), (4, 90, 4, True),
    (6, 90, 4, False), (6, 90, 4, True), (8, 90, 4, False), (8, 45, 8, True),
]


def first_period(scene) -> float:
    """Period (s) of the model's first elastic mode about the rest state."""
    ocp = ocp_model(scene, controls=["root_torque"])
    return 2.0 * np.pi / float(elastic_modes(ocp, ocp.x_rest)[0][1])


def solve(task, overrides=(), intervals=None, degree=None) -> dict:
    """One task's row."""
    elements, degrees, periods, bounded = task
    scene = load_scene(SCENE, overrides=[f"beam.elements={elements}", *overrides])
    angle, T = np.radians(degrees), periods * first_period(scene)
    bound = None
    if bounded:
        I_pin = pin_inertia(ocp_model(scene, controls=["root_torque"]))
        bound = BOUND_SHARE * 6.0 * I_pin * angle / T**2
    r = rest_to_rest(scene, angle, T, torque_bound=bound, intervals=intervals, degree=degree)
    return {"elements": elements, "angle_deg": degrees, "periods": periods, "T": T,
            "torque_bound": bound, "converged": r.converged, "status": r.status,
            "iterations": r.iterations, "wall_time": r.wall_time, "objective": r.objective,
            "residual": r.residual_vibration, "rigid_residual": r.rigid_residual_vibration,
            "ratio": r.rigid_residual_vibration / r.residual_vibration,
            "peak_torque": float(np.abs(r.torque).max()),
            "starts": [list(x) for x in r.starts]}


def _starts(row) -> str:
    """The guesses IPOPT started from, with their iterations: "sine 54" or "sine 500, linear 252"."""
    return ", ".join(f"{name} {n}" for name, n, _ in row.get("starts", [])) or "-"


def markdown(data: dict) -> str:
    """The docs' table from the data file."""
    rows = ["| elements | angle (deg) | T (periods) | bound (N m) | converged | iterations | "
            "starts | wall (s) | int tau^2 / rigid | residual (m) | rigid residual (m) | ratio |",
            "|---:|---:|---:|---:|---|---:|---|---:|---:|---:|---:|---:|"]
    for r in data["tasks"]:
        bound = "-" if r["torque_bound"] is None else f"{r['torque_bound']:.3g}"
        rows.append(f"| {r['elements']} | {r['angle_deg']} | {r['periods']} | {bound} | "
                    f"{'yes' if r['converged'] else 'no'} | {r['iterations']} | {_starts(r)} | "
                    f"{r['wall_time']:.0f} | {r['objective']:.3f} | {r['residual']:.2e} | "
                    f"{r['rigid_residual']:.2e} | {r['ratio']:.0f} |")
    p = data["perturbed"]
    if data["tasks"]:
        rows.append("")
        rows.append(f"E x (1 + 1e-12) on the first task: {p['iterations']} iterations against "
                    f"{data['tasks'][0]['iterations']} "
                    f"({'converged' if p['converged'] else 'failed'}).")
    return "\n".join(rows)


def main(argv=None) -> dict:
    """Solve every task (or the quick ones), write and print the results."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="two tasks on a small grid")
    p.add_argument("--json", default=None, help="default benchmarks/data/ocp_tasks.json")
    p.add_argument("--markdown", action="store_true", help="print the docs' table from the data")
    args = p.parse_args(argv)
    if args.markdown:
        data = json.loads(Path(args.json or DATA).read_text())
        print(markdown(data))
        return data
    prov = provenance.envelope(provenance.command("benchmarks.ocp_tasks", argv))
    tasks, grid = (TASKS[:2], {"intervals": 20, "degree": 3}) if args.quick else (TASKS, {})
    path = provenance.output(args.json, DATA, args.quick)
    E = load_scene(SCENE).material.E
    perturbed = solve(TASKS[0], [f"material.E={E * (1 + 1e-12)!r}"], **grid)
    data = {"tasks": [], "perturbed": perturbed, "grid": grid or "defaults"}
    for task in tasks:
        start = time.perf_counter()
        data["tasks"].append(solve(task, **grid))
        row = data["tasks"][-1]
        print(f"{task}: {row['status']}, {row['iterations']} iterations, "
              f"ratio {row['ratio']:.0f} ({time.perf_counter() - start:.0f} s)", flush=True)
        if path:  # after every task: a stopped study keeps what it measured
            provenance.write_json(path, data, prov)
    print(markdown(data))
    return data


if __name__ == "__main__":
    main()
