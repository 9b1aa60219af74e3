"""Scan of solver settings on one scene: node-position error against CPU for every setting.

The error of a run is the largest distance (m) of any node from the same node of a converged run
of the same model and mesh (``REFERENCE``, checked against a run 10x looser), over the scene's
output times: what ``solver.accuracy`` promises (docs/scenes.md). The scan crosses the DAE form,
the BDF order and the tolerances (``grid``); CPU is the integration's (``stats["cpu_time"]``,
the least of ``repeats`` runs) on the compiled model, loaded before timing.

    python -m benchmarks.accuracy_scan SCENE.toml [--set key=value ...] [--json FILE]
    python -m benchmarks.accuracy_scan --quick     # 6 elements, 0.2 s, 3 tolerances (~20 s)
    python -m benchmarks.accuracy_scan SCENE.toml --orders 5 --rtols 1e-6 --json F --append

Used by :mod:`benchmarks.accuracy_calibration`, which runs it over the shipped scenes.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ancf_core.run.check import node_positions
from ancf_core.engine.integrate import IntegrationError
from ancf_core.model.build import build_model
from ancf_core.scene import load_scene
from ancf_core.run.simulation import simulate
from ancf_core.engine.options import SolverOptions

from benchmarks import provenance

REFERENCE = {"integrator": "ida", "rtol": 1e-10, "atol": 1e-12, "atol_v": 0.0, "max_order": 5}
"""Integrator and tolerances of the converged run (IDA named: left to the accuracy, a fine mesh
would get Bathe's scheme); the reference check at 10x looser is in the JSON."""
RTOLS = [10.0 ** (-k / 2) for k in range(4, 19)]  # 1e-2 .. 1e-9, half decades
ORDERS = (2, 3, 5)
ATOL_RATIOS = (1.0, 1e-2)  # atol = rtol x ratio (m, and - for the slopes)
VEL_RATIOS = (None, 1.0, 10.0, 100.0)  # atol_v = rtol x ratio (m/s); None: atol_v = atol
MAX_STEPS = 20_000
"""Steps allowed per output interval by default (:meth:`Runner.run`); the scan caps each
setting at 5x the reference's average instead (:func:`scan`)."""


def position_error(results, reference, scene) -> float:
    """Largest node distance (m) of ``results`` from ``reference`` over the times both reached;
    inf when ``results`` stopped early."""
    a, b = node_positions(results, scene), node_positions(reference, scene)
    if len(a) < len(b):
        return math.inf
    return float(np.linalg.norm(a - b, axis=2).max())


def grid(forms, orders=ORDERS, vel_ratios=VEL_RATIOS, rtols=RTOLS,
         order2_floor: float | None = 1e-7) -> list[dict]:
    """The settings scanned: every form x order x rtol x atol ratio x velocity ratio; order 2
    only down to ``order2_floor`` (None: every rtol)."""
    out = []
    for form, order, rtol, ar, vr in itertools.product(forms, orders, rtols, ATOL_RATIOS,
                                                        vel_ratios):
        atol = rtol * ar
        atol_v = 0.0 if vr is None else rtol * vr
        if vr is not None and atol_v <= atol:
            continue  # the same as atol_v = atol, or a tighter velocity than position tolerance
        if order <= 2 and order2_floor is not None and rtol < order2_floor:
            continue  # BDF-2 takes 10-100x the steps of BDF-5 there: never the cheapest
        out.append({"method": form, "max_order": order, "rtol": rtol, "atol": atol,
                    "atol_v": atol_v})
    return out


class Runner:
    """Runs one scene at given solver settings on a model built (and compiled) once."""

    def __init__(self, scene):
        self.scene = scene
        self.models = {}

    def options(self, setting: dict) -> SolverOptions:
        """The scene's options with ``setting`` (solver keys) applied, compiled."""
        return SolverOptions.of(self.scene, compiled=True).but(**setting)

    def run(self, setting: dict, repeats: int = 1, max_steps: int = MAX_STEPS):
        """(results or None, least CPU s, steps, failure) of the scene at ``setting``."""
        options = self.options({"max_steps": max_steps, **setting})
        form = options.method
        if form not in self.models:
            self.models[form] = build_model(replace(self.scene, solver=replace(
                self.scene.solver, method=form)))
        model = self.models[form]
        scene = model.scene
        best, results, failure = math.inf, None, None
        for _ in range(repeats):
            try:
                r = simulate(scene, options, progress=False, model=model)
            except IntegrationError as err:
                return err.results, math.inf, err.results.stats.get("nsteps"), str(err)
            best = min(best, r.stats["cpu_time"])
            results = r
        return results, best, results.stats["nsteps"], failure


def reference_run(runner, form: str, rtol: float = REFERENCE["rtol"]):
    """(results, check in m) of the converged run at ``rtol`` (atol = rtol / 100), the check
    being its node distance from a run at 10x looser tolerances."""
    ref_setting = {**REFERENCE, "method": form, "rtol": rtol, "atol": rtol / 100}
    ref, _, _, failure = runner.run(ref_setting, max_steps=10_000_000)
    if failure:
        raise RuntimeError(f"reference run failed: {failure}")
    check, _, _, _ = runner.run({**ref_setting, "rtol": rtol * 10, "atol": rtol / 10},
                                max_steps=10_000_000)
    return ref, position_error(check, ref, runner.scene)


def scan(scene, forms=None, settings=None, repeats: int = 2, log=print,
         reference_rtol: float = REFERENCE["rtol"]) -> dict:
    """Reference, its check and every setting of ``settings`` (default :func:`grid`) on
    ``scene``: ``{"reference_check_m", "rows": [{setting, error_m, cpu_s, steps}]}``.
    ``reference_rtol``: the stiff steel scenes stall at 1e-10 (their residual's round-off
    exceeds it) and take 1e-8."""
    runner = Runner(scene)
    forms = forms or (scene.solver.method,)
    ref, check_m = reference_run(runner, forms[0], reference_rtol)
    out = {"reference": {**REFERENCE, "rtol": reference_rtol, "atol": reference_rtol / 100},
           "reference_check_m": check_m, "rows": []}
    # a setting that needs several times the reference's steps is never the cheapest: capped at
    # 5x the reference's average per output interval, a crawling setting fails in seconds
    cap = max(200, 5 * ref.stats["nsteps"] // max(1, len(ref["time"]) - 1))
    out["max_steps_per_output"] = cap
    for setting in settings or grid(forms):
        results, cpu, steps, failure = runner.run(setting, repeats, max_steps=cap)
        err = position_error(results, ref, scene) if results is not None else math.inf
        row = {**setting, "error_m": None if math.isinf(err) else err,
               "cpu_s": None if math.isinf(cpu) else cpu, "steps": steps, "failure": failure}
        out["rows"].append(row)
        log(f"  {setting}: error {err:.2e} m, CPU {cpu:.4f} s, {steps} steps")
    return out


def cheapest(rows: list[dict], target: float) -> dict | None:
    """The least-CPU row whose error is at most ``target`` (m), None if no row reaches it."""
    ok = [r for r in rows if r["error_m"] is not None and r["cpu_s"] is not None
          and r["error_m"] <= target]
    return min(ok, key=lambda r: r["cpu_s"]) if ok else None


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene", nargs="?")
    p.add_argument("--set", action="append", default=[], dest="overrides")
    p.add_argument("--forms", nargs="*", default=None)
    p.add_argument("--orders", nargs="*", type=int, default=list(ORDERS))
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--reference-rtol", type=float, default=REFERENCE["rtol"])
    p.add_argument("--json", default=None)
    p.add_argument("--rtols", nargs="*", type=float, default=None, help="instead of the grid's")
    p.add_argument("--vel-ratios", nargs="*", type=float, default=None,
                   help="atol_v / rtol (0: atol_v = atol) instead of the grid's")
    p.add_argument("--append", action="store_true",
                   help="add the settings to the scan in --json: its reference is run again at "
                        "the stored tolerances, settings already there are skipped")
    p.add_argument("--quick", action="store_true",
                   help="the 6-element pendulum's 0.2 s, rtol 1e-3/1e-5/1e-7, orders 2 and 5")
    args = p.parse_args(argv)
    prov = provenance.envelope(provenance.command("benchmarks.accuracy_scan", argv))
    overrides = args.overrides
    if args.quick:
        args.scene = args.scene or "examples/scenes/pendulum_6el.toml"
        overrides = ["solver.t_end=0.2", *overrides]
        args.orders, args.repeats = [2, 5], 1
    scene = load_scene(args.scene, overrides=overrides)
    forms = args.forms or [scene.solver.method]
    rtols = args.rtols or ([1e-3, 1e-5, 1e-7] if args.quick else RTOLS)
    vel_ratios = VEL_RATIOS if args.vel_ratios is None else \
        tuple(None if r == 0 else r for r in args.vel_ratios)
    settings = grid(forms, args.orders, vel_ratios, rtols,
                    order2_floor=None if args.rtols else 1e-7)  # rtols asked for are run
    stored = None
    if args.append:
        if not args.json or not Path(args.json).exists():
            p.error(f"--append needs --json naming a stored scan, not {args.json!r}")
        stored = json.loads(Path(args.json).read_text())
        keys = ("method", "max_order", "rtol", "atol", "atol_v")
        have = {tuple(r[k] for k in keys) for r in stored["rows"]}
        settings = [x for x in settings if tuple(x[k] for k in keys) not in have]
        args.reference_rtol = stored["reference"]["rtol"]
    result = scan(scene, forms, settings, repeats=args.repeats,
                  reference_rtol=args.reference_rtol)
    if stored is not None:
        # the file's envelope is now the appending run's; the earlier rows keep theirs
        result["rows"] = stored["rows"] + result["rows"]
        result["earlier_provenance"] = stored.get("earlier_provenance", stored["provenance"])
    for target in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        print(target, cheapest(result["rows"], target))
    if args.json:
        provenance.write_json(args.json, result, prov)
    return result


if __name__ == "__main__":
    main()
