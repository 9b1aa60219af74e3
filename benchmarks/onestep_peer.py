"""One-step integrators against Exudyn: the largest fixed step that meets a tip accuracy, and its
CPU, on meshes of 6 to 96 cable elements (issue 30's first table, rerun with the new integrators).

::

    pin  o=====================================o  tip     the default pendulum with the cable
       root (0, 0)        n cable elements                 element (examples/scenes/
                                                           pendulum_cable.toml, n elements),
                                                           released from rest, t in [0, 1] s

Per mesh and per method, the tip error is the largest tip distance (m) over the output times
0, 0.01, ..., 1 s from the code's OWN converged run of the same mesh (ours: IDA at
:data:`benchmarks.exudyn_peer.REF_TOL`; Exudyn: its step ``LADDER[0] / 2**EXUDYN_REF_K``):

* ours, ``solver.integrator = "bathe"`` and ``"generalized_alpha"`` (``rho_inf`` ``RHO_INF``) at
  the fixed steps (``solver.step``) of the ladder ``LADDER`` (0.01 s over 1, 2, 3, 4, 6, ...),
  walked down from 1e-2 s until the error is below the finest of ``TARGETS``; per target the
  largest step that meets it;
* ours at the defaults (``solver.accuracy`` 1e-5 m, nothing else set) and with only
  ``solver.accuracy`` set to each target: the integrator and its tolerances are the accuracy's
  choice (``ancf_core.engine.accuracy.integrator_for``: Bathe where BDF-5's step would be held
  by the fastest mode);
* Exudyn's ObjectANCFCable2D with generalized-alpha (:func:`benchmarks.exudyn_model.run_exudyn`:
  modified Newton, EigenSparse, index-3 pin) at spectral radius ``RHO_INF``, issue 30's setting,
  on the same ladder.

The runs chosen are then timed: CPU is ``time.process_time`` of the ``simulate`` call (ours,
compiled; the model built once per mesh, outside) or of ``SolveDynamic`` (Exudyn; building and
``Assemble`` outside), the least of ``--repeats`` rounds, each round running every chosen setting
of a mesh once (interleaved). Steps and Newton iterations per step come from each code's counters
(IDA reports residual evaluations, its Newton iterations plus those of the consistent start).
The growth exponent of a method is the slope of log CPU against log n over the meshes measured.

    python -m benchmarks.onestep_peer [--elements 6 12 24 48 96] [--repeats 3] [--json FILE]
    python -m benchmarks.onestep_peer --quick     # 6 elements, 1e-3 m only, one round, no file
    python -m benchmarks.onestep_peer --element shear   # the shear element against the cable

With ``--element shear`` or ``shear_locking_free`` the same beam with that element (no peer:
issue 30 asks them measured against the cable's cost and their own references), each mesh's
runs timed in the same rounds as the cable's with only ``solver.accuracy`` set; writes
``benchmarks/data/onestep_peer_<element>.json``.

Exudyn is the optional extra ``bench``. Writes ``benchmarks/data/onestep_peer.json``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ancf_core.engine.options import SolverOptions
from ancf_core.model.build import build_model
from ancf_core.run.simulation import simulate
from ancf_core.scene import load_scene

from benchmarks import provenance
from benchmarks.exudyn_model import run_exudyn
from benchmarks.exudyn_peer import CABLE_SCENE, REF_TOL, max_distance, tip

ROOT = Path(__file__).resolve().parents[1]
JSON_OUT = ROOT / "benchmarks" / "data" / "onestep_peer.json"
ELEMENTS = (6, 24, 96)
TARGETS = (1e-3, 1e-5)  # m, tip accuracies of issue 30's table
# s; the output step 0.01 s divided by 1, 2, 3, 4, 6, 8, ... 128 (halvings with the thirds
# between them, so that every step divides 0.01 s and neighbours differ by 1.33-1.5x, not 2x: a
# second-order method's error then moves 1.8-2.3x a rung). 1e-2/128 = 7.8e-5 s is 3x below
# issue 30's 2.5e-4 s for 1e-5 m, room for a method that needs more.
LADDER = tuple(1e-2 / m for m in (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128))
# Exudyn's reference step 1e-2 / 2^10 = 9.8e-6 s; its second order puts the reference's own
# error at ~(9.8e-6 / 2.5e-4)^2 * 1e-5 m ~ 1.5e-8 m, far below the finest target
EXUDYN_REF_K = 10
RHO_INF = 0.6  # generalized-alpha's spectral radius at infinity, ours and Exudyn's (issue 30)
ONE_STEP = ("bathe", "generalized_alpha")
# ours with nothing set / with only solver.accuracy set: the integrator is the accuracy's choice
IDA_DEFAULTS, IDA_ACCURACY, EXUDYN = "defaults", "accuracy only", "exudyn"
CABLE_ACCURACY = "cable, accuracy only"  # a shear element's study: the cable on the same mesh
METHODS = (*ONE_STEP, IDA_ACCURACY, IDA_DEFAULTS, EXUDYN)


# ------------------------------------------------------------------------------------ the runs
def cable_scene(n: int):
    """The default pendulum with ``n`` cable elements (examples/scenes/pendulum_cable.toml)."""
    return load_scene(CABLE_SCENE, overrides=[f"beam.elements={n}"])


def with_solver(scene, **solver):
    """``scene`` with these ``[solver]`` keys."""
    return replace(scene, solver=replace(scene.solver, **solver))


def run_ours(scene, model, **solver) -> dict:
    """One compiled ``simulate`` of ``scene`` with ``solver`` keys: CPU (s), steps, Newton
    iterations, the tip (N, 2) (m), and the failure (None when it reached t_end)."""
    s = with_solver(scene, **solver)
    options = SolverOptions.of(s, compiled=True)
    c0 = time.process_time()
    r = simulate(s, options, model=model, progress=False)
    cpu = time.process_time() - c0
    st = r.stats
    # the settings the run used, with those solver.accuracy chose (IDA's order and tolerances)
    keys = ("max_order", "rtol", "atol", "atol_v") if options.integrator == "ida" else (
        "rho_inf", "step") if options.integrator == "generalized_alpha" else ("step",)
    used = {k: st["options"][k] for k in ("integrator", *keys)}
    return {"cpu_s": cpu, "options": used, "steps": int(st["nsteps"]),
            "newton": int(st.get("nniters", st["nfevals"])),
            "fails": int(st.get("netfails", 0) + st.get("nncfails", 0)),
            "tip": tip(r), "failure": r.failure}


def run_peer(scene, h: float) -> dict:
    """One Exudyn generalized-alpha run at step ``h`` (s), spectral radius ``RHO_INF``."""
    out = run_exudyn(scene, h, {"spectral_radius": RHO_INF})
    return {**out, "options": None, "fails": None, "failure": None}


def error_of(run: dict, ref: np.ndarray) -> float | None:
    """Tip error (m) of ``run`` from ``ref``; None for a run that stopped early."""
    if run["failure"] is not None or run["tip"].shape != ref.shape:
        return None
    return max_distance(run["tip"], ref)


def ladder(runner, ref: np.ndarray, finest: float) -> list[dict]:
    """``runner(h)`` down ``LADDER`` until the error is <= ``finest`` (m): rows of step (s),
    error (m, None: failed), steps and Newton iterations per step."""
    rows = []
    for h in LADDER:
        r = runner(h)
        err = error_of(r, ref)
        rows.append({"step_s": h, "error_m": err, "steps": r["steps"],
                     "newton_per_step": r["newton"] / max(r["steps"], 1), "fails": r["fails"],
                     "failure": r["failure"]})
        if err is not None and err <= finest:
            break
    return rows


def largest_step(rows: list[dict], target: float) -> float | None:
    """The largest step (s) of a ladder whose run meets ``target`` (m), else None."""
    ok = [r["step_s"] for r in rows if r["error_m"] is not None and r["error_m"] <= target]
    return max(ok) if ok else None


# ------------------------------------------------------------------------------------ one mesh
def study_mesh(n: int, targets, repeats: int, element: str = "cable") -> dict:
    """Ladders, references and timed choices of one mesh of ``n`` elements of ``element``:
    against Exudyn for the cable; for a shear element (no peer) against the cable's own run
    with only ``solver.accuracy`` set on the same mesh (:data:`CABLE_ACCURACY`)."""
    scene = cable_scene(n)
    if element != "cable":
        cable, cable_model = scene, build_model(scene)
        scene = load_scene(CABLE_SCENE, overrides=[f"beam.elements={n}",
                                                   f"beam.element={element}"])
    model = build_model(scene)
    rtol, atol = REF_TOL
    ref = run_ours(scene, model, rtol=rtol, atol=atol)
    out = {"elements": n, "element": element, "references": {
        "ours": {"setting": f"IDA rtol={rtol:g}, atol={atol:g}", "steps": ref["steps"]}}}
    finest = min(targets)
    runners = {m: (lambda h, m=m: run_ours(scene, model, integrator=m, step=h,
                                           **({"rho_inf": RHO_INF} if m != "bathe" else {})))
               for m in ONE_STEP}
    refs = {m: ref["tip"] for m in ONE_STEP}
    if element == "cable":
        peer_ref = run_peer(scene, LADDER[0] / 2**EXUDYN_REF_K)
        peer_check = run_peer(scene, LADDER[0] / 2 ** (EXUDYN_REF_K - 1))
        out["references"]["exudyn"] = {
            "step_s": LADDER[0] / 2**EXUDYN_REF_K,
            "check_difference_m": max_distance(peer_ref["tip"], peer_check["tip"])}
        runners[EXUDYN] = lambda h: run_peer(scene, h)
        refs[EXUDYN] = peer_ref["tip"]
    out["ladders"] = {m: ladder(run, refs[m], finest) for m, run in runners.items()}
    jobs = {}  # (method, target) -> (callable, reference)
    for m, run in runners.items():
        for t in targets:
            h = largest_step(out["ladders"][m], t)
            if h is not None:
                jobs[(m, t)] = (lambda run=run, h=h: run(h), refs[m], {"step_s": h})
    for t in targets:
        jobs[(IDA_ACCURACY, t)] = (lambda t=t: run_ours(scene, model, accuracy=t), ref["tip"],
                                   {"accuracy_m": t})
    jobs[(IDA_DEFAULTS, None)] = (lambda: run_ours(scene, model), ref["tip"], {})
    if element != "cable":
        cable_ref = run_ours(cable, cable_model, rtol=rtol, atol=atol)["tip"]
        for t in targets:
            jobs[(CABLE_ACCURACY, t)] = (lambda t=t: run_ours(cable, cable_model, accuracy=t),
                                         cable_ref, {"accuracy_m": t})
    out["timed"] = _timed(jobs, repeats)
    return out


def _timed(jobs: dict, repeats: int) -> list[dict]:
    """Every job once per round, ``repeats`` rounds; per job the least CPU and its counters."""
    cpu = {k: [] for k in jobs}
    last = {}
    for _ in range(repeats):
        for key, (job, _ref, _setting) in jobs.items():
            last[key] = job()
            cpu[key].append(last[key]["cpu_s"])
    rows = []
    for key, (_job, ref, setting) in jobs.items():
        r = last[key]
        rows.append({"method": key[0], "target_m": key[1], **setting, "cpu_s": min(cpu[key]),
                     "cpu_rounds_s": cpu[key], "options": r["options"], "steps": r["steps"],
                     "newton_per_step": r["newton"] / max(r["steps"], 1), "fails": r["fails"],
                     "error_m": error_of(r, ref)})
    return rows


# ------------------------------------------------------------------------------------ analysis
def pick(mesh: dict, method: str, target: float | None) -> dict | None:
    """The timed row of ``method`` for ``target`` (IDA's defaults: any target)."""
    for r in mesh["timed"]:
        if r["method"] == method and (method == IDA_DEFAULTS or r["target_m"] == target):
            return r
    return None


def exponents(meshes: list[dict], targets) -> dict:
    """Slope of log CPU against log n per method and target (None with fewer than 2 meshes)."""
    out = {}
    for t in targets:
        for m in (*METHODS, CABLE_ACCURACY):
            pts = [(mesh["elements"], r["cpu_s"]) for mesh in meshes
                   if (r := pick(mesh, m, t)) is not None]
            key = m if m == IDA_DEFAULTS else f"{m}, {t:g} m"
            if len(pts) >= 2 and key not in out:
                n, c = np.log(np.array(pts, float)).T
                out[key] = float(np.polyfit(n, c, 1)[0])
    return out


def markdown_element(meshes: list[dict], targets, exps: dict) -> str:
    """A shear element's tables, one per target: CPU (h, steps, Newton/step), and with only
    ``solver.accuracy`` set its CPU over the cable's on the same mesh."""
    lines = []
    for t in targets:
        lines += [f"\nAt {t:g} m (tip error over 1 s against the element's converged run):\n",
                  "| elements | Bathe | gen.-alpha | accuracy only | cable, accuracy only | "
                  "accuracy only / cable | defaults |", "|---|---|---|---|---|---|---|"]
        for mesh in meshes:
            cells = [_cell(pick(mesh, m, t)) for m in (*ONE_STEP, IDA_ACCURACY, CABLE_ACCURACY)]
            alone, cable = pick(mesh, IDA_ACCURACY, t), pick(mesh, CABLE_ACCURACY, t)
            ratio = f"{alone['cpu_s'] / cable['cpu_s']:.2f}" if alone and cable else "-"
            lines.append(f"| {mesh['elements']} | " + " | ".join(cells) + f" | {ratio} | "
                         f"{_cell(pick(mesh, IDA_DEFAULTS, None))} |")
    return "\n".join(lines + _exponent_lines(exps))


def markdown(meshes: list[dict], targets, exps: dict) -> str:
    """Issue 30's table, one per target: CPU (h, steps, Newton/step) and ours / Exudyn."""
    lines = []
    for t in targets:
        lines += [f"\nAt {t:g} m (tip error over 1 s against each code's converged run):\n",
                  "| elements | Bathe | gen.-alpha | accuracy only | Exudyn gen.-alpha | "
                  "best ours / Exudyn | accuracy only / Exudyn | defaults |", "|---|---|---|---|---|---|---|---|"]
        for mesh in meshes:
            cells = [_cell(pick(mesh, m, t)) for m in (*ONE_STEP, IDA_ACCURACY, EXUDYN,)]
            ours = [r for m in (*ONE_STEP, IDA_ACCURACY)
                    if (r := pick(mesh, m, t)) and r["error_m"] is not None and r["error_m"] <= t]
            peer = pick(mesh, EXUDYN, t)
            ratio = (f"{min(r['cpu_s'] for r in ours) / peer['cpu_s']:.2f}"
                     f" ({_name(min(ours, key=lambda r: r['cpu_s'])['method'])})"
                     if ours and peer else "-")
            alone = pick(mesh, IDA_ACCURACY, t)
            alone_ratio = (f"{alone['cpu_s'] / peer['cpu_s']:.2f}" + (
                "" if alone["error_m"] is not None and alone["error_m"] <= t else " (missed)")
                if alone and peer else "-")
            lines.append(f"| {mesh['elements']} | " + " | ".join(cells) + f" | {ratio} | "
                         f"{alone_ratio} | {_cell(pick(mesh, IDA_DEFAULTS, None))} |")
    return "\n".join(lines + _exponent_lines(exps))


def _exponent_lines(exps: dict) -> list[str]:
    """The growth exponents' table (:func:`exponents`) as Markdown lines."""
    return ["\nGrowth exponents of CPU with n (least squares of log CPU on log n):\n",
            "| method | exponent |", "|---|---|",
            *(f"| {_name(k)} | {v:.2f} |" for k, v in exps.items())]


def _name(key: str) -> str:
    names = {"bathe": "Bathe", "generalized_alpha": "gen.-alpha", EXUDYN: "Exudyn",
             IDA_ACCURACY: "accuracy only", IDA_DEFAULTS: "defaults"}
    head, _, tail = key.partition(", ")
    return names.get(head, head) + (f", {tail}" if tail else "")


def _cell(r: dict | None) -> str:
    if r is None:
        return "not reached"
    h = f"h {r['step_s']:.3g} s, " if "step_s" in r else ""
    if "step_s" not in r and r.get("options"):  # the accuracy's integrator
        h = f"{_name(r['options']['integrator'])}, "
    err = "failed" if r["error_m"] is None else f"{r['error_m']:.1e} m"
    return (f"{_ms(r['cpu_s'])} ({h}{r['steps']} steps, {r['newton_per_step']:.1f} N/step, "
            f"{err})")


def _ms(s: float) -> str:
    return f"{s:.2f} s" if s >= 1 else f"{1e3 * s:.3g} ms"


def main(argv=None) -> dict:
    """Run the study, print the Markdown tables, write the JSON; return the results."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--elements", type=int, nargs="+", default=None,
                   help=f"meshes (default {' '.join(map(str, ELEMENTS))})")
    p.add_argument("--repeats", type=int, default=None, help="timing rounds (default 3, quick 1)")
    p.add_argument("--quick", action="store_true",
                   help="6 elements, 1e-3 m only, one round; writes nothing unless --json")
    p.add_argument("--element", default="cable", choices=("cable", "shear", "shear_locking_free"),
                   help="the element (default cable, against Exudyn; the shear elements against "
                        "the cable's own cost; writes data/onestep_peer_<element>.json)")
    p.add_argument("--json", default=None, help=f"default {JSON_OUT.relative_to(ROOT)}")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.onestep_peer", argv),
                               extra=("exudyn",))
    elements = args.elements or ((6,) if args.quick else ELEMENTS)
    targets = TARGETS[:1] if args.quick else TARGETS
    repeats = args.repeats or (1 if args.quick else 3)
    meshes = []
    for n in elements:
        w0 = time.perf_counter()
        meshes.append(study_mesh(n, targets, repeats, args.element))
        meshes[-1]["wall_s"] = round(time.perf_counter() - w0, 1)
        print(f"{n} elements: {meshes[-1]['wall_s']} s", flush=True)
    exps = exponents(meshes, targets)
    info = {"settings": {"targets_m": list(targets), "ladder_s": list(LADDER), "rho_inf": RHO_INF,
                         "repeats": repeats, "ours": "compiled, index1", "element": args.element,
                         "exudyn": "GeneralizedAlpha, modified Newton, EigenSparse, index 3"},
            "meshes": meshes, "exponents": exps}
    text = (markdown if args.element == "cable" else markdown_element)(meshes, targets, exps)
    print(text)
    default = JSON_OUT if args.element == "cable" else JSON_OUT.with_name(
        f"onestep_peer_{args.element}.json")
    path = provenance.output(args.json, default, args.quick)
    if path:
        info["markdown"] = text
        provenance.write_json(path, info, prov)
    return info


if __name__ == "__main__":
    main()
