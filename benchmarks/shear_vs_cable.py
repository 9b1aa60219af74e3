"""Shear-deformable vs cable element on the paper's pendulum: CPU time, at equal accuracy.

::

    pin  o===========================================o  tip     L = 1.2 m, 0.02 m x 0.08 m,
       root (0, 0)   12 shear or 12 cable elements                E = 0.7 MPa, released from rest

Omar & Shabana (2001, section 6) report the shear-deformable model "two times faster" than the
Euler-Bernoulli (cable) model. This script measures, side by side, with the shipped scenes
``pendulum_12el`` / ``pendulum_cable`` (g = 9.81 m/s^2) and ``pendulum_g50`` /
``pendulum_cable_g50`` (g = 50 m/s^2):

1. ``default``: CPU time at rtol 1e-6, atol 1e-8 (the defaults when the study was made, pinned), interpreted and
   JIT-compiled, with the integrator statistics;
2. ``accuracy``: interpreted and JIT-compiled, a tolerance sweep rtol = 1e-4 .. 1e-8 (half
   decades, atol = rtol / 100) against a tight reference of the same model (rtol 1e-10,
   atol 1e-12; see ``TIGHT`` for g = 50), the tip error max_t |r_tip - r_tip,ref| and the CPU
   time; the loosest tolerance whose error is at most ``TARGET_ERROR`` and the cheapest run
   reaching each error level of ``LEVELS``;
3. ``stiffness``: linearised frequencies of the pinned beam at rest (the range the integrator
   must cope with);
4. ``mesh``: the discretisation error of both elements (6 to 48 elements against 48), and the
   shear element with nu = 0 (no Poisson locking) against the cable.

CPU times are ``stats["cpu_time"] - stats["build_cpu_time"]`` of :func:`ancf_core.run.simulation.simulate`
(IDAS only; the integrator's construction and, when compiled, finding or first compiling the
model's libraries are left out), the minimum over ``--repeats`` runs. Shear and cable runs alternate, so that
both see the same machine load.

    python -m benchmarks.shear_vs_cable [--repeats 3] [--parts default accuracy stiffness mesh]
                                        [--json FILE] [--quick]

About 8 minutes with ``--repeats 5`` on two cores. It prints Markdown tables
(``docs/reproduction.md`` quotes them) and writes the numbers only where ``--json`` says
(``docs/reproduction.md``: ``--json benchmarks/data/shear_vs_cable.json``). ``--quick``: one
run per timing, the parts ``default`` and ``stiffness`` unless ``--parts`` names others.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.engine.integrate import IntegrationError
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from casadi_models.spectrum import rest_modes

from benchmarks import provenance

SCENES = Path(__file__).resolve().parents[1] / "examples" / "scenes"
CASES = {  # g (m/s^2) -> {element: scene file}
    "9.81": {"shear": "pendulum_12el.toml", "cable": "pendulum_cable.toml"},
    "50": {"shear": "pendulum_g50.toml", "cable": "pendulum_cable_g50.toml"},
}
RTOLS = (1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8)  # atol = rtol / 100
TIGHT = {  # (rtol, atol) of the references
    # The cable at atol 1e-12 stops at t = 0 (IDA_CONV_FAIL) since IDACalcIC's trial step became
    # 1 ms (commit 302ec43); atol 1e-11, as in benchmarks/exudyn_peer.py (1.4e-10 m from rtol 1e-9).
    ("9.81", "shear"): (1e-10, 1e-12), ("9.81", "cable"): (1e-10, 1e-11),
    # At g = 50, rtol 1e-10 / atol 1e-12 stops at t = 0 (IDACalcIC: IDA_LINESEARCH_FAIL) for both
    # elements, and the cable also fails (IDA_CONV_FAIL at t ~ 1e-14 s) with atol 1e-11 and with
    # rtol 3e-10 / atol 3e-12: the tightest settings that ran are used.
    ("50", "shear"): (1e-10, 1e-11), ("50", "cable"): (1e-9, 1e-11),
}
TARGET_ERROR = 1e-4  # m, "equal accuracy" of the tip
LEVELS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)  # m, error levels for the work-precision comparison
MESHES = (6, 12, 24, 48)


def scene_of(g: str, element: str, overrides=()):
    """The shipped scene of ``CASES[g][element]`` with ``overrides``; no ry outputs (shear)."""
    return load_scene(SCENES / CASES[g][element],
                      overrides=["outputs.ry_norm_at=[]", *overrides])


def tolerance(rtol: float, atol: float) -> list[str]:
    """Scene overrides for IDAS tolerances."""
    return [f"solver.rtol={rtol!r}", f"solver.atol={atol!r}"]


def timed(scene, repeats: int, compiled: bool = False) -> dict:
    """Run ``scene`` ``repeats`` times; the last results and the minimum IDAS CPU time (s)."""
    model = build_model(scene)
    best, results = np.inf, None
    for _ in range(repeats):
        try:
            results = simulate(scene, SolverOptions.of(scene, compiled=compiled),
                               model=model,
                               progress=False)
        except IntegrationError as err:
            return {"results": None, "cpu": None, "failure": str(err)}
        s = results.stats
        best = min(best, s["cpu_time"] - s["build_cpu_time"])
    return {"results": results, "cpu": best, "failure": None,
            # the interpreted backends count no error-test failures: netfails None there
            **{k: results.stats.get(k) for k in ("nsteps", "nfevals", "nlinsetups", "netfails")},
            "wall": results.stats["wall_time"], "n": model.beam.n}


def tip_error(results, reference) -> float:
    """max_t |r_tip - r_tip,ref| (m) over the common output times."""
    return float(np.max(np.hypot(results["tip_x"] - reference["tip_x"],
                                 results["tip_y"] - reference["tip_y"])))


# --- 1. default tolerances ----------------------------------------------------------------------

def part_default(repeats: int) -> list[dict]:
    """CPU time and statistics at rtol 1e-6 / atol 1e-8, interpreted and compiled."""
    rows = []
    for g in CASES:
        for compiled in (False, True):
            for element in ("shear", "cable"):
                run = timed(scene_of(g, element, tolerance(1e-6, 1e-8)), repeats, compiled)
                run.pop("results")
                rows.append({"g": g, "element": element, "compiled": compiled, **run})
    return rows


# --- 2. equal accuracy --------------------------------------------------------------------------

def part_accuracy(repeats: int, compiled: bool = False) -> dict:
    """Tolerance sweep against a tight reference per (g, element); see the module docstring."""
    out = {}
    for g in CASES:
        refs = {el: timed(scene_of(g, el, tolerance(*TIGHT[g, el])), 1, compiled)
                for el in ("shear", "cable")}
        for el, ref in refs.items():  # a sweep against no reference measures nothing
            if ref["failure"]:
                raise RuntimeError(f"reference g = {g}, {el}, {TIGHT[g, el]}: {ref['failure']}")
        sweep = {"shear": [], "cable": []}
        for rtol in RTOLS:
            for element in ("shear", "cable"):
                run = timed(scene_of(g, element, tolerance(rtol, rtol / 100)), repeats, compiled)
                ref = refs[element]["results"]
                err = None if run["results"] is None or ref is None else \
                    tip_error(run.pop("results"), ref)
                run.pop("results", None)
                sweep[element].append({"rtol": rtol, "error": err, **run})
        out[g] = {"reference": {el: {"tol": TIGHT[g, el], "cpu": r["cpu"],
                                     "nsteps": r.get("nsteps"), "failure": r["failure"]}
                                for el, r in refs.items()},
                  "sweep": sweep, "at_target": at_accuracy(sweep, TARGET_ERROR),
                  "levels": {lvl: at_level(sweep, lvl) for lvl in LEVELS}}
    return out


def at_accuracy(sweep: dict, target: float) -> dict:
    """Per element, the loosest swept tolerance whose tip error is at most ``target``."""
    pick = {}
    for element, points in sweep.items():
        ok = [p for p in points if p["error"] is not None and p["error"] <= target]
        pick[element] = max(ok, key=lambda p: p["rtol"]) if ok else None
    return pick


def at_level(sweep: dict, level: float) -> dict:
    """Per element, the cheapest swept run whose tip error is at most ``level`` (m)."""
    pick = {}
    for element, points in sweep.items():
        ok = [p for p in points if p["error"] is not None and p["error"] <= level]
        pick[element] = min(ok, key=lambda p: p["cpu"]) if ok else None
    return pick


# --- 3. stiffness -------------------------------------------------------------------------------

def frequencies(scene) -> np.ndarray:
    """Angular frequencies (rad/s) of the pinned beam linearised at rest, ascending."""
    model = build_model(scene)
    # the model's beam carries unit Young's modulus (E is a parameter of the system), so the
    # stiffness comes from the system's Q, not from model.beam
    u = model.default_u() if model.system.u.numel() else None
    return rest_modes(model.system, model.beam.e0, u)[0]


def part_stiffness() -> dict:
    """Lowest flexible and highest frequency, and how many lie above 1000 rad/s, per element."""
    out = {}
    for element in ("shear", "cable"):
        w = frequencies(scene_of("9.81", element))
        flexible = w[w > 1e-3 * w.max()]
        out[element] = {"lowest": float(flexible[0]), "highest": float(w[-1]),
                        "above_1000": int(np.sum(w > 1000.0)), "modes": len(w)}
    return out


# --- 4. mesh ------------------------------------------------------------------------------------

def part_mesh() -> dict:
    """Tip error of 6..48 elements against 48 (g = 9.81), and the element difference with nu = 0."""
    runs = {(el, n): timed(scene_of("9.81", el, [f"beam.elements={n}"]), 1)
            for n in MESHES for el in ("shear", "cable")}
    fine = f"beam.elements={MESHES[-1]}"
    shear_nu0 = timed(scene_of("9.81", "shear", [fine, "material.nu=0.0"]), 1)["results"]
    finest = {el: runs[el, MESHES[-1]]["results"] for el in ("shear", "cable")}
    table = {f"{el}_{n}": {"error": tip_error(runs[el, n]["results"], finest[el]),
                           "cpu": runs[el, n]["cpu"], "nsteps": runs[el, n].get("nsteps")}
             for el in ("shear", "cable") for n in MESHES[:-1]}
    for el in ("shear", "cable"):
        table[f"{el}_{MESHES[-1]}"] = {"error": 0.0, "cpu": runs[el, MESHES[-1]]["cpu"],
                                       "nsteps": runs[el, MESHES[-1]].get("nsteps")}
    table[f"shear_vs_cable_{MESHES[-1]}"] = {"error": tip_error(finest["shear"], finest["cable"])}
    table[f"shear_nu0_vs_cable_{MESHES[-1]}"] = {"error": tip_error(shear_nu0, finest["cable"])}
    return table


# --- report -------------------------------------------------------------------------------------

def report(numbers: dict) -> str:
    """Markdown tables of every part that was run."""
    lines = []
    if "default" in numbers:
        lines += ["| g | element | compiled | coordinates | CPU (s) | steps | f evals | lin. setups "
                  "| err. test fails | wall (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| {r['g']} | {r['element']} | {r['compiled']} | {r.get('n')} | {_f(r['cpu'])} | "
                  f"{r.get('nsteps')} | {r.get('nfevals')} | {r.get('nlinsetups')} | "
                  f"{'-' if r.get('netfails') is None else r['netfails']} | "
                  f"{_f(r.get('wall'))} |" for r in numbers["default"]]
    for mode, g, acc in [(m, g, a) for m, by_g in numbers.get("accuracy", {}).items()
                         for g, a in by_g.items()]:
        lines += ["", f"{mode}, g = {g} m/s^2, references: " + ", ".join(
            f"{el} rtol {r['tol'][0]:g} atol {r['tol'][1]:g} ({_f(r['cpu'])} s, {r['nsteps']} steps)"
            for el, r in acc["reference"].items()), "",
                  "| rtol | shear tip error (m) | shear CPU (s) | shear steps | cable tip error (m) "
                  "| cable CPU (s) | cable steps |", "|---|---|---|---|---|---|---|"]
        for s, c in zip(acc["sweep"]["shear"], acc["sweep"]["cable"]):
            lines.append(f"| {s['rtol']:g} | {_e(s['error'])} | {_f(s['cpu'])} | {s.get('nsteps')} "
                         f"| {_e(c['error'])} | {_f(c['cpu'])} | {c.get('nsteps')} |")
        lines += ["", "| tip error at most (m) | shear: rtol, CPU (s) | cable: rtol, CPU (s) "
                  "| CPU shear / cable |", "|---|---|---|---|"]
        for lvl, pick in acc["levels"].items():
            s, c = pick["shear"], pick["cable"]
            ratio = s["cpu"] / c["cpu"] if s and c else None
            lines.append(f"| {lvl:g} | {_pick(s)} | {_pick(c)} | {_f(ratio)} |")
        s, c = acc["at_target"]["shear"], acc["at_target"]["cable"]
        lines.append(f"\nloosest rtol with error <= {TARGET_ERROR:g} m: shear {_pick(s)}, "
                     f"cable {_pick(c)}; CPU ratio {_f(s['cpu'] / c['cpu'] if s and c else None)}")
    if "stiffness" in numbers:
        lines += ["", "| element | modes | lowest flexible (rad/s) | highest (rad/s) | > 1000 rad/s |",
                  "|---|---|---|---|---|"]
        lines += [f"| {el} | {s['modes']} | {s['lowest']:.4g} | {s['highest']:.4g} | {s['above_1000']} |"
                  for el, s in numbers["stiffness"].items()]
    if "mesh" in numbers:
        lines += ["", "| run | tip error max_t (m) | CPU (s) | steps |", "|---|---|---|---|"]
        lines += [f"| {k} | {v['error']:.3e} | {_f(v.get('cpu'))} | {v.get('nsteps', '')} |"
                  for k, v in numbers["mesh"].items()]
    return "\n".join(lines)


def _f(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def _e(x) -> str:
    return "failed" if x is None else f"{x:.2e}"


def _pick(p) -> str:
    return "none" if p is None else f"{p['rtol']:g}, {p['cpu']:.3f} ({p['error']:.1e} m)"


PARTS = ("default", "accuracy", "stiffness", "mesh")


def run(repeats: int = 3, parts=PARTS) -> dict:
    """Run the chosen parts; return their numbers (see the module docstring)."""
    numbers = {}
    if "default" in parts:
        numbers["default"] = part_default(repeats)
    if "accuracy" in parts:
        numbers["accuracy"] = {mode: part_accuracy(repeats, mode == "compiled")
                               for mode in ("interpreted", "compiled")}
    if "stiffness" in parts:
        numbers["stiffness"] = part_stiffness()
    if "mesh" in parts:
        numbers["mesh"] = part_mesh()
    return numbers


def main(argv=None) -> dict:
    """Run the parts named on the command line, print their tables, write JSON if asked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=None,
                        help="runs per timing, minimum taken (default 3, quick 1)")
    parser.add_argument("--parts", nargs="+", default=None, choices=PARTS,
                        help="default all (quick: default stiffness)")
    parser.add_argument("--json", type=Path, help="also write the numbers as JSON")
    parser.add_argument("--quick", action="store_true", help="one run per timing, two parts")
    args = parser.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.shear_vs_cable", argv))
    repeats = args.repeats or (1 if args.quick else 3)
    parts = tuple(args.parts or (("default", "stiffness") if args.quick else PARTS))
    result = run(repeats, parts)
    print(report(result))
    if args.json:
        provenance.write_json(args.json, result, prov)
    return result


if __name__ == "__main__":
    main()
